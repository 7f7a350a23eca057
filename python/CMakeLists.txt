# Python bindings (pybind11): filled in by python/quadgnc_module.cpp.
