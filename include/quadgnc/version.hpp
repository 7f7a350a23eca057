#pragma once
// quadgnc version, kept in step with project(VERSION) in CMakeLists.txt.
namespace quadgnc {
inline constexpr const char* kVersion = "0.1.0";
}  // namespace quadgnc
