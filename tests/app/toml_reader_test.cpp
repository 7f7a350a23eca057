#include "app/toml_reader.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <limits>

#include "quadgnc/error.hpp"

namespace quadgnc::app {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TableReader, ReadsTypedValuesAndDefaults) {
  auto doc = TomlDocument::from_string(
      "name = 'hop'\n[vehicle]\nmass_kg = 2\ninertia_kgm2 = [0.1, 0.2, 0.3]\n", "t.toml");
  auto root = doc.root();
  EXPECT_EQ(root.string("name", ""), "hop");
  auto vehicle = root.table("vehicle");
  EXPECT_DOUBLE_EQ(vehicle.number("mass_kg", 1.0, NumberCheck::kPositive), 2.0);
  EXPECT_DOUBLE_EQ(vehicle.number("arm_m", 0.25), 0.25);
  EXPECT_DOUBLE_EQ(vehicle.vec3("inertia_kgm2")->z(), 0.3);
  EXPECT_NO_THROW(vehicle.finish());
  EXPECT_NO_THROW(root.finish());
}

TEST(TableReader, UnknownKeyIsNamedWithItsLine) {
  auto doc = TomlDocument::from_string("[vehicle]\nmass_kg = 2\nmass_kq = 3\n", "t.toml");
  auto vehicle = doc.root().table("vehicle");
  (void)vehicle.number("mass_kg");
  const std::string msg = error_of([&] { vehicle.finish(); });
  EXPECT_NE(msg.find("vehicle.mass_kq"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown key"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 3"), std::string::npos) << msg;
}

TEST(TableReader, RejectsNanWrongTypesAndBadVectors) {
  auto doc = TomlDocument::from_string(
      "a = nan\nb = 'x'\nc = [1, 2]\nd = -1\ne = inf\nf = 'tbvq'\n", "t.toml");
  auto r = doc.root();
  EXPECT_NE(error_of([&] { (void)r.number("a"); }).find("a: must be a number, got nan"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)r.number("b"); }).find("got a string"), std::string::npos);
  EXPECT_NE(error_of([&] { (void)r.vec3("c"); }).find("3-vector"), std::string::npos);
  EXPECT_NE(error_of([&] { (void)r.number("d", NumberCheck::kPositive); }).find("positive"),
            std::string::npos);
  EXPECT_NE(error_of([&] { (void)r.number("e"); }).find("finite"), std::string::npos);
  EXPECT_DOUBLE_EQ(r.number("e", NumberCheck::kFinite, true).value(),
                   std::numeric_limits<double>::infinity());
  EXPECT_NE(error_of([&] {
              (void)r.string("f", "", {"tbvp", "tracking"});
            }).find("one of"),
            std::string::npos);
}

TEST(TomlDocument, SyntaxErrorNamesSourceAndLine) {
  const std::string msg =
      error_of([] { (void)TomlDocument::from_string("a = 1\nb = = 2\n", "bad.toml"); });
  EXPECT_NE(msg.find("bad.toml: line 2"), std::string::npos) << msg;
}

}  // namespace
}  // namespace quadgnc::app
