#pragma once
// Private to the app layer: strict reading of TOML scenario tables.
//
// A TableReader wraps one table and hands out typed values by key. Every key
// it hands out is marked as used; finish() then rejects any key that was not
// asked for, so a misspelt key ("mass_kq") is an error naming the key instead
// of a silently ignored default. Every error is a quadgnc::InputError whose
// field is the dotted path of the key ("vehicle.mass_kg") and whose reason
// says what was expected, what was found and where (line:column).
//
//   TableReader vehicle = root.table("vehicle");          // empty if absent
//   params.mass_kg = vehicle.number("mass_kg", params.mass_kg, Positive{});
//   vehicle.finish();
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace toml {
inline namespace v3 {
class table;
class node;
class array;
}  // namespace v3
}  // namespace toml

namespace quadgnc::app {

/// What a number must satisfy beyond being finite.
enum class NumberCheck {
  kFinite,       ///< any finite value
  kPositive,     ///< > 0
  kNonNegative,  ///< >= 0
};

class TableReader {
 public:
  /// `table` may be null (absent table: every getter returns its default).
  TableReader(const toml::table* table, std::string path);

  /// Dotted path of this table ("" for the root).
  [[nodiscard]] const std::string& path() const { return path_; }
  /// Dotted path of a key in this table.
  [[nodiscard]] std::string field(std::string_view key) const;

  [[nodiscard]] bool present() const { return table_ != nullptr; }
  [[nodiscard]] bool has(std::string_view key) const;
  /// The key holds a table (`[a.key]`), not an array of tables or a value.
  [[nodiscard]] bool is_table(std::string_view key) const;

  /// A number (TOML integer or float). NaN and infinities are rejected
  /// unless `allow_infinite`, in which case +-inf (TOML `inf`) is accepted.
  std::optional<double> number(std::string_view key, NumberCheck check = NumberCheck::kFinite,
                               bool allow_infinite = false);
  double number(std::string_view key, double fallback, NumberCheck check = NumberCheck::kFinite,
                bool allow_infinite = false);

  std::optional<std::int64_t> integer(std::string_view key);
  std::int64_t integer(std::string_view key, std::int64_t fallback, std::int64_t min,
                       std::int64_t max);

  std::optional<std::string> string(std::string_view key);
  std::string string(std::string_view key, const std::string& fallback,
                     const std::vector<std::string>& allowed = {});

  std::optional<bool> boolean(std::string_view key);
  bool boolean(std::string_view key, bool fallback);

  /// A 3-vector of finite numbers, e.g. `position_m = [10, 10, 10]`.
  std::optional<Eigen::Vector3d> vec3(std::string_view key);
  Eigen::Vector3d vec3(std::string_view key, const Eigen::Vector3d& fallback);

  /// A 2-vector of finite numbers, e.g. `center_m = [3, 4]`.
  std::optional<Eigen::Vector2d> vec2(std::string_view key);

  /// An array of 2-vectors, e.g. `polygon_m = [[0,0],[4,0],[4,3]]`.
  std::optional<std::vector<Eigen::Vector2d>> vec2_list(std::string_view key);

  /// An array of finite numbers of any length (>= min_length).
  std::optional<std::vector<double>> numbers(std::string_view key, std::size_t min_length = 0);

  /// An array of 3-vectors, e.g. `points_m = [[0,0,1],[1,0,1]]`.
  std::optional<std::vector<Eigen::Vector3d>> vec3_list(std::string_view key);

  /// An array of arrays of strings, e.g. `pairs = [["x","z"],["y","x"]]`.
  std::optional<std::vector<std::vector<std::string>>> string_lists(std::string_view key);

  /// A sub-table (absent -> a reader over nothing). `path` names it in
  /// errors instead of this table's path + key when given.
  TableReader table(std::string_view key, const std::string& path = "");

  /// An array of tables (`[[gusts]]`); absent -> empty.
  std::vector<TableReader> tables(std::string_view key);

  /// Rejects every key of this table that no getter asked for.
  void finish() const;

  /// Error about `key` of this table, with its source position.
  [[noreturn]] void fail(std::string_view key, const std::string& reason) const;
  // vec2_list, vec3_list: an array of N-vectors written as `shape`.
  template <int N>
  std::optional<std::vector<Eigen::Matrix<double, N, 1>>> fixed_vec_list(std::string_view key,
                                                                         const char* shape);

 private:
  const toml::node* lookup(std::string_view key);
  [[nodiscard]] std::string where(const toml::node& node) const;

  const toml::table* table_;
  std::string path_;
  std::set<std::string, std::less<>> used_;
};

/// Parses TOML text; syntax errors become InputError("<source>", "line L:C: ...").
/// The returned table must outlive the readers made from it.
class TomlDocument {
 public:
  static TomlDocument from_file(const std::string& path);
  static TomlDocument from_string(std::string_view text, const std::string& source_name);
  TomlDocument(TomlDocument&&) noexcept;
  TomlDocument& operator=(TomlDocument&&) noexcept;
  ~TomlDocument();

  TableReader root();
  [[nodiscard]] const std::string& source_name() const { return source_name_; }

 private:
  TomlDocument();
  struct Impl;
  Impl* impl_ = nullptr;
  std::string source_name_;
};

}  // namespace quadgnc::app
