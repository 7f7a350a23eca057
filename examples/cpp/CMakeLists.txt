# A program outside the quadgnc tree that uses the installed library:
#   cmake --install build --prefix /opt/quadgnc
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=/opt/quadgnc
#   cmake --build build-example && build-example/fly_thesis_tbvp scenarios/thesis-tbvp.toml
cmake_minimum_required(VERSION 3.25)
project(quadgnc_example_cpp LANGUAGES CXX)

find_package(quadgnc 0.1 REQUIRED)

add_executable(fly_thesis_tbvp fly_thesis_tbvp.cpp)
target_link_libraries(fly_thesis_tbvp PRIVATE quadgnc::quadgnc)
