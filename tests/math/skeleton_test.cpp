#include <gtest/gtest.h>
#include "quadgnc/version.hpp"
TEST(Skeleton, VersionIsSet) { EXPECT_STRNE(quadgnc::kVersion, ""); }
