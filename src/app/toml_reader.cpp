#include "toml_reader.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "quadgnc/error.hpp"

namespace quadgnc::app {
namespace {

std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

std::string format_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::optional<double> as_double(const toml::node& node) {
  if (const auto* f = node.as_floating_point()) return f->get();
  if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
  return std::nullopt;
}

}  // namespace

TableReader::TableReader(const toml::table* table, std::string path)
    : table_(table), path_(std::move(path)) {}

std::string TableReader::field(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool TableReader::has(std::string_view key) const {
  return table_ != nullptr && table_->contains(key);
}

bool TableReader::is_table(std::string_view key) const {
  if (table_ == nullptr) return false;
  const toml::node* node = table_->get(key);
  return node != nullptr && node->is_table();
}

std::string TableReader::where(const toml::node& node) const {
  const auto& begin = node.source().begin;
  if (begin.line == 0) return "";
  return " (line " + std::to_string(begin.line) + ")";
}

void TableReader::fail(std::string_view key, const std::string& reason) const {
  std::string suffix;
  if (table_ != nullptr) {
    if (const toml::node* node = table_->get(key)) suffix = where(*node);
  }
  throw InputError(field(key), reason + suffix);
}

const toml::node* TableReader::lookup(std::string_view key) {
  if (table_ == nullptr) return nullptr;
  const toml::node* node = table_->get(key);
  if (node != nullptr) used_.emplace(key);
  return node;
}

std::optional<double> TableReader::number(std::string_view key, NumberCheck check,
                                          bool allow_infinite) {
  const toml::node* node = lookup(key);
  if (node == nullptr) return std::nullopt;
  const auto value = as_double(*node);
  if (!value) fail(key, "must be a number, got " + type_name(*node));
  const double v = *value;
  if (std::isnan(v)) fail(key, "must be a number, got nan");
  if (std::isinf(v) && !allow_infinite) fail(key, "must be finite, got " + format_number(v));
  if (check == NumberCheck::kPositive && !(v > 0.0)) {
    fail(key, "must be positive, got " + format_number(v));
  }
  if (check == NumberCheck::kNonNegative && !(v >= 0.0)) {
    fail(key, "must be non-negative, got " + format_number(v));
  }
  return v;
}

double TableReader::number(std::string_view key, double fallback, NumberCheck check,
                           bool allow_infinite) {
  return number(key, check, allow_infinite).value_or(fallback);
}

std::optional<std::int64_t> TableReader::integer(std::string_view key) {
  const toml::node* node = lookup(key);
  if (node == nullptr) return std::nullopt;
  if (const auto* i = node->as_integer()) return i->get();
  if (const auto* f = node->as_floating_point()) {
    const double v = f->get();
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 9.0e15) {
      return static_cast<std::int64_t>(v);
    }
  }
  fail(key, "must be an integer, got " + type_name(*node));
}

std::int64_t TableReader::integer(std::string_view key, std::int64_t fallback, std::int64_t min,
                                  std::int64_t max) {
  const auto v = integer(key);
  if (!v) return fallback;
  if (*v < min || *v > max) {
    fail(key, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                  std::to_string(*v));
  }
  return *v;
}

std::optional<std::string> TableReader::string(std::string_view key) {
  const toml::node* node = lookup(key);
  if (node == nullptr) return std::nullopt;
  if (const auto* s = node->as_string()) return s->get();
  fail(key, "must be a string, got " + type_name(*node));
}

std::string TableReader::string(std::string_view key, const std::string& fallback,
                                const std::vector<std::string>& allowed) {
  const auto v = string(key);
  if (!v) return fallback;
  if (!allowed.empty()) {
    bool ok = false;
    std::string list;
    for (const auto& a : allowed) {
      ok = ok || a == *v;
      list += (list.empty() ? "\"" : ", \"") + a + "\"";
    }
    if (!ok) fail(key, "must be one of " + list + ", got \"" + *v + "\"");
  }
  return *v;
}

std::optional<bool> TableReader::boolean(std::string_view key) {
  const toml::node* node = lookup(key);
  if (node == nullptr) return std::nullopt;
  if (const auto* b = node->as_boolean()) return b->get();
  fail(key, "must be true or false, got " + type_name(*node));
}

bool TableReader::boolean(std::string_view key, bool fallback) {
  return boolean(key).value_or(fallback);
}

std::optional<std::vector<double>> TableReader::numbers(std::string_view key,
                                                        std::size_t min_length) {
  const toml::node* node = lookup(key);
  if (node == nullptr) return std::nullopt;
  const auto* arr = node->as_array();
  if (arr == nullptr) fail(key, "must be an array of numbers, got " + type_name(*node));
  std::vector<double> out;
  out.reserve(arr->size());
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto v = as_double(*arr->get(i));
    if (!v) {
      fail(key,
           "element " + std::to_string(i) + " must be a number, got " + type_name(*arr->get(i)));
    }
    if (!std::isfinite(*v)) {
      fail(key, "element " + std::to_string(i) + " must be finite, got " + format_number(*v));
    }
    out.push_back(*v);
  }
  if (out.size() < min_length) {
    fail(key, "must have at least " + std::to_string(min_length) + " elements, got " +
                  std::to_string(out.size()));
  }
  return out;
}

std::optional<Eigen::Vector3d> TableReader::vec3(std::string_view key) {
  const auto v = numbers(key);
  if (!v) return std::nullopt;
  if (v->size() != 3) {
    fail(key, "must be a 3-vector [x, y, z], got " + std::to_string(v->size()) + " elements");
  }
  return Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
}

Eigen::Vector3d TableReader::vec3(std::string_view key, const Eigen::Vector3d& fallback) {
  return vec3(key).value_or(fallback);
}

std::optional<Eigen::Vector2d> TableReader::vec2(std::string_view key) {
  const auto v = numbers(key);
  if (!v) return std::nullopt;
  if (v->size() != 2) {
    fail(key, "must be a 2-vector [x, y], got " + std::to_string(v->size()) + " elements");
  }
  return Eigen::Vector2d((*v)[0], (*v)[1]);
}

template <int N>
std::optional<std::vector<Eigen::Matrix<double, N, 1>>> TableReader::fixed_vec_list(
    std::string_view key, const char* shape) {
  const toml::node* node = lookup(key);
  if (node == nullptr) return std::nullopt;
  const auto* arr = node->as_array();
  if (arr == nullptr) {
    fail(key, std::string("must be an array of ") + std::to_string(N) + "-vectors [" + shape +
                  ", ...], got " + type_name(*node));
  }
  std::vector<Eigen::Matrix<double, N, 1>> out;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto* row = arr->get(i)->as_array();
    if (row == nullptr || row->size() != N) {
      fail(key,
           "element " + std::to_string(i) + " must be a " + std::to_string(N) + "-vector " + shape);
    }
    Eigen::Matrix<double, N, 1> v;
    for (int j = 0; j < N; ++j) {
      const auto d = as_double(*row->get(static_cast<std::size_t>(j)));
      if (!d || !std::isfinite(*d)) {
        fail(key, "element " + std::to_string(i) + " must hold finite numbers");
      }
      v[j] = *d;
    }
    out.push_back(v);
  }
  return out;
}

std::optional<std::vector<Eigen::Vector2d>> TableReader::vec2_list(std::string_view key) {
  return fixed_vec_list<2>(key, "[x, y]");
}

std::optional<std::vector<Eigen::Vector3d>> TableReader::vec3_list(std::string_view key) {
  return fixed_vec_list<3>(key, "[x, y, z]");
}

std::optional<std::vector<std::vector<std::string>>> TableReader::string_lists(
    std::string_view key) {
  const toml::node* node = lookup(key);
  if (node == nullptr) return std::nullopt;
  const auto* arr = node->as_array();
  if (arr == nullptr) fail(key, "must be an array of arrays of strings, got " + type_name(*node));
  std::vector<std::vector<std::string>> out;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto* row = arr->get(i)->as_array();
    if (row == nullptr) fail(key, "element " + std::to_string(i) + " must be an array of strings");
    std::vector<std::string> items;
    for (std::size_t j = 0; j < row->size(); ++j) {
      const auto* s = row->get(j)->as_string();
      if (s == nullptr) {
        fail(key, "element " + std::to_string(i) + " must hold strings only");
      }
      items.push_back(s->get());
    }
    out.push_back(std::move(items));
  }
  return out;
}

TableReader TableReader::table(std::string_view key, const std::string& path) {
  const toml::node* node = lookup(key);
  const std::string name = path.empty() ? field(key) : path;
  if (node == nullptr) return TableReader(nullptr, name);
  const auto* t = node->as_table();
  if (t == nullptr) fail(key, "must be a table, got " + type_name(*node));
  return TableReader(t, name);
}

std::vector<TableReader> TableReader::tables(std::string_view key) {
  std::vector<TableReader> out;
  const toml::node* node = lookup(key);
  if (node == nullptr) return out;
  const auto* arr = node->as_array();
  if (arr == nullptr) fail(key, "must be an array of tables ([[" + field(key) + "]])");
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const auto* t = arr->get(i)->as_table();
    if (t == nullptr) fail(key, "element " + std::to_string(i) + " must be a table");
    out.emplace_back(t, field(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

void TableReader::finish() const {
  if (table_ == nullptr) return;
  for (const auto& [key, node] : *table_) {
    if (used_.find(key.str()) == used_.end()) {
      throw InputError(field(key.str()), "unknown key" + where(node));
    }
  }
}

struct TomlDocument::Impl {
  toml::table table;
};

TomlDocument::TomlDocument() : impl_(new Impl) {}
TomlDocument::TomlDocument(TomlDocument&& other) noexcept
    : impl_(other.impl_), source_name_(std::move(other.source_name_)) {
  other.impl_ = nullptr;
}
TomlDocument& TomlDocument::operator=(TomlDocument&& other) noexcept {
  if (this != &other) {
    delete impl_;
    impl_ = other.impl_;
    other.impl_ = nullptr;
    source_name_ = std::move(other.source_name_);
  }
  return *this;
}
TomlDocument::~TomlDocument() { delete impl_; }

TomlDocument TomlDocument::from_string(std::string_view text, const std::string& source_name) {
  TomlDocument doc;
  doc.source_name_ = source_name;
  try {
    doc.impl_->table = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw InputError(source_name, "line " + std::to_string(b.line) + ":" +
                                      std::to_string(b.column) + ": " +
                                      std::string(e.description()));
  }
  return doc;
}

TomlDocument TomlDocument::from_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open the scenario file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return from_string(buffer.str(), path);
}

TableReader TomlDocument::root() { return TableReader(&impl_->table, ""); }

}  // namespace quadgnc::app
