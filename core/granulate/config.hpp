#pragma once
// Configuration framework: every config struct lists its fields once, in a `describe(V&)` member template,
// and three visitors use that single list — the YAML reader (parse + validate, with file, key path, value,
// expectation and line in every error), the YAML writer (`granulate check` prints the resolved configuration)
// and the documentation writer (docs/config.md is generated from it, so docs and code cannot drift).
//
//   struct Foo {
//     double density = 1500;
//     template <class V> void describe(V& v) {
//       v.num("density", density, Spec("Solid density").unit("kg/m^3").gt(0));
//     }
//   };
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "granulate/vec3.hpp"

namespace granulate::cfg {

/// Numeric constraint, e.g. (0, inf) or [0, 1].
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  bool contains(double x) const {
    if (lo_open ? !(x > lo) : !(x >= lo)) return false;
    if (hi_open ? !(x < hi) : !(x <= hi)) return false;
    return true;
  }
  bool unbounded() const { return std::isinf(lo) && std::isinf(hi); }
  std::string describe() const;  // "> 0", "in [0, 1]", ...
};

/// What a field is: documentation, unit, constraint, whether it must be given.
struct Spec {
  std::string doc, unit_;
  Range range;
  bool required_ = false;
  explicit Spec(std::string d) : doc(std::move(d)) {}
  Spec& unit(std::string u) { unit_ = std::move(u); return *this; }
  Spec& gt(double v) { range.lo = v; range.lo_open = true; return *this; }
  Spec& ge(double v) { range.lo = v; range.lo_open = false; return *this; }
  Spec& lt(double v) { range.hi = v; range.hi_open = true; return *this; }
  Spec& le(double v) { range.hi = v; range.hi_open = false; return *this; }
  Spec& required() { required_ = true; return *this; }
};

/// A number or the word `auto` (std::nullopt).
using AutoNumber = std::optional<double>;

/// One problem found in a configuration.
struct Issue {
  std::string file;
  int line = 0;  // 1-based, 0 = unknown
  std::string path, value, expected;
  std::string str() const;
};

/// Thrown after reading or validation when at least one issue was found; what() lists them all.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(std::vector<Issue> issues);
  const std::vector<Issue>& issues() const { return issues_; }

 private:
  std::vector<Issue> issues_;
};

/// Remembers the line of every key read, so semantic checks done after parsing can point at the line.
class Locations {
 public:
  void set(const std::string& path, int line) { lines_[path] = line; }
  int line(const std::string& path) const;  // walks up to the nearest known parent
  bool has(const std::string& path) const { return lines_.count(path) != 0; }  // this exact key was given
 private:
  std::map<std::string, int> lines_;
};

/// Collects issues; used both by the reader and by semantic validation after reading.
class Diagnostics {
 public:
  Diagnostics(std::string file, std::shared_ptr<Locations> loc) : file_(std::move(file)), loc_(std::move(loc)) {}
  void error(const std::string& path, const std::string& value, const std::string& expected);
  void error_at(const std::string& path, int line, const std::string& value, const std::string& expected);
  bool ok() const { return issues_.empty(); }
  void throw_if_errors() const {
    if (!issues_.empty()) throw ConfigError(issues_);
  }
  const std::string& file() const { return file_; }
  Locations& locations() { return *loc_; }

 private:
  std::string file_;
  std::shared_ptr<Locations> loc_;
  std::vector<Issue> issues_;
};

std::string join_path(const std::string& parent, const std::string& key);
std::string format_number(double v);  // shortest round-trip representation
std::string format_vec3(const Vec3& v); // "[x, y, z]"

// ---------------------------------------------------------------------------------------------------------
// Reader
// ---------------------------------------------------------------------------------------------------------
class Reader {
 public:
  Reader(YAML::Node node, std::string path, Diagnostics& diag) : node_(std::move(node)), path_(std::move(path)), diag_(diag) {}

  void num(const char* key, double& x, const Spec& s);
  void auto_num(const char* key, AutoNumber& x, const Spec& s);
  void integer(const char* key, long long& x, const Spec& s);
  void integer(const char* key, int& x, const Spec& s) {
    long long v = x;
    integer(key, v, s);
    x = static_cast<int>(v);
  }
  void flag(const char* key, bool& x, const Spec& s);
  void text(const char* key, std::string& x, const Spec& s);
  void choice(const char* key, std::string& x, const std::vector<std::string>& options, const Spec& s);
  void vec3(const char* key, Vec3& x, const Spec& s);
  void num_list(const char* key, std::vector<double>& x, const Spec& s);
  void opt_num(const char* key, std::optional<double>& x, const Spec& s) {
    double v = 0;
    YAML::Node n = child(key, s);
    if (n && parse_double(key, n, s, v)) x = v;
  }
  void str_list(const char* key, std::vector<std::string>& x, const Spec& s);

  template <class T>
  void section(const char* key, T& x, const Spec& s) {
    YAML::Node n = child(key, s);
    if (!n) return;
    if (!n.IsMap()) return type_error(key, n, "a mapping (section)");
    Reader sub(n, join_path(path_, key), diag_);
    x.describe(sub);
    sub.finish();
  }
  template <class T>
  void optional_section(const char* key, std::optional<T>& x, const Spec& s) {
    YAML::Node n = child(key, s);
    if (!n) return;
    if (n.IsNull()) { x.reset(); return; }
    if (!n.IsMap()) return type_error(key, n, "a mapping (section)");
    if (!x) x.emplace();
    Reader sub(n, join_path(path_, key), diag_);
    x->describe(sub);
    sub.finish();
  }
  template <class T>
  void list(const char* key, std::vector<T>& x, const Spec& s) {
    YAML::Node n = child(key, s);
    if (!n) return;
    if (!n.IsSequence()) return type_error(key, n, "a list");
    x.clear();
    x.resize(n.size());
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string p = join_path(path_, key) + "[" + std::to_string(i) + "]";
      diag_.locations().set(p, line_of(n[i]));
      if (!n[i].IsMap()) {
        diag_.error_at(p, line_of(n[i]), scalar_text(n[i]), "a mapping (list entry)");
        continue;
      }
      Reader sub(n[i], p, diag_);
      x[i].describe(sub);
      sub.finish();
    }
  }
  /// Reports keys present in the YAML mapping that no field claimed.
  void finish();

  const std::string& path() const { return path_; }
  Diagnostics& diag() { return diag_; }
  static int line_of(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }
  static std::string scalar_text(const YAML::Node& n);

 private:
  YAML::Node child(const char* key, const Spec& s);
  void type_error(const char* key, const YAML::Node& n, const std::string& expected);
  bool parse_double(const char* key, const YAML::Node& n, const Spec& s, double& out);

  YAML::Node node_;
  std::string path_;
  Diagnostics& diag_;
  std::vector<std::string> seen_;
};

// ---------------------------------------------------------------------------------------------------------
// Writer: resolved configuration as YAML
// ---------------------------------------------------------------------------------------------------------
class Writer {
 public:
  explicit Writer(YAML::Emitter& out) : out_(out) {}
  void num(const char* key, double& x, const Spec&) { out_ << YAML::Key << key << YAML::Value << format_number(x); }
  void auto_num(const char* key, AutoNumber& x, const Spec&) {
    out_ << YAML::Key << key << YAML::Value;
    if (x) out_ << format_number(*x); else out_ << "auto";
  }
  void integer(const char* key, long long& x, const Spec&) { out_ << YAML::Key << key << YAML::Value << x; }
  void integer(const char* key, int& x, const Spec&) { out_ << YAML::Key << key << YAML::Value << x; }
  void flag(const char* key, bool& x, const Spec&) { out_ << YAML::Key << key << YAML::Value << (x ? "true" : "false"); }
  void text(const char* key, std::string& x, const Spec&) { out_ << YAML::Key << key << YAML::Value << x; }
  void choice(const char* key, std::string& x, const std::vector<std::string>&, const Spec&) { text(key, x, Spec("")); }
  void vec3(const char* key, Vec3& x, const Spec&) {
    out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << format_number(x.x) << format_number(x.y)
         << format_number(x.z) << YAML::EndSeq;
  }
  void num_list(const char* key, std::vector<double>& x, const Spec&) {
    out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (double v : x) out_ << format_number(v);
    out_ << YAML::EndSeq;
  }
  void opt_num(const char* key, std::optional<double>& x, const Spec&) {
    if (x) out_ << YAML::Key << key << YAML::Value << format_number(*x);
  }
  void str_list(const char* key, std::vector<std::string>& x, const Spec&) {
    out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (auto& v : x) out_ << v;
    out_ << YAML::EndSeq;
  }
  template <class T>
  void section(const char* key, T& x, const Spec&) {
    out_ << YAML::Key << key << YAML::Value << YAML::BeginMap;
    x.describe(*this);
    out_ << YAML::EndMap;
  }
  template <class T>
  void optional_section(const char* key, std::optional<T>& x, const Spec& s) {
    if (x) section(key, *x, s);
  }
  template <class T>
  void list(const char* key, std::vector<T>& x, const Spec&) {
    out_ << YAML::Key << key << YAML::Value << YAML::BeginSeq;
    for (auto& e : x) {
      out_ << YAML::BeginMap;
      e.describe(*this);
      out_ << YAML::EndMap;
    }
    out_ << YAML::EndSeq;
  }

 private:
  YAML::Emitter& out_;
};

template <class T>
std::string to_yaml(T& root) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  Writer w(out);
  root.describe(w);
  out << YAML::EndMap;
  return out.c_str();
}

// ---------------------------------------------------------------------------------------------------------
// Documentation writer: one markdown table row per key, defaults taken from the struct's initialisers.
// ---------------------------------------------------------------------------------------------------------
class DocWriter {
 public:
  explicit DocWriter(std::ostream& os, std::string prefix = "") : os_(os), prefix_(std::move(prefix)) {}
  void num(const char* key, double& x, const Spec& s) { row(key, "number", format_number(x), s); }
  void auto_num(const char* key, AutoNumber& x, const Spec& s) {
    row(key, "number or `auto`", x ? format_number(*x) : "auto", s);
  }
  void integer(const char* key, long long& x, const Spec& s) { row(key, "integer", std::to_string(x), s); }
  void integer(const char* key, int& x, const Spec& s) { row(key, "integer", std::to_string(x), s); }
  void flag(const char* key, bool& x, const Spec& s) { row(key, "bool", x ? "true" : "false", s); }
  void text(const char* key, std::string& x, const Spec& s) { row(key, "string", x.empty() ? "" : "`" + x + "`", s); }
  void choice(const char* key, std::string& x, const std::vector<std::string>& options, const Spec& s);
  void vec3(const char* key, Vec3& x, const Spec& s) { row(key, "[x, y, z]", format_vec3(x), s); }
  void num_list(const char* key, std::vector<double>&, const Spec& s) { row(key, "list of numbers", "", s); }
  void opt_num(const char* key, std::optional<double>& x, const Spec& s) {
    row(key, "number", x ? format_number(*x) : "inherited", s);
  }
  void str_list(const char* key, std::vector<std::string>&, const Spec& s) { row(key, "list of strings", "", s); }
  template <class T>
  void section(const char* key, T& x, const Spec& s) {
    row(key, "section", "", s);
    DocWriter sub(os_, join_path(prefix_, key));
    T copy = x;
    copy.describe(sub);
  }
  template <class T>
  void optional_section(const char* key, std::optional<T>& x, const Spec& s) {
    row(key, "optional section", "absent", s);
    DocWriter sub(os_, join_path(prefix_, key));
    T copy = x ? *x : T{};
    copy.describe(sub);
  }
  template <class T>
  void list(const char* key, std::vector<T>&, const Spec& s) {
    row(key, "list of sections", "[]", s);
    DocWriter sub(os_, join_path(prefix_, key) + "[]");
    T e{};
    e.describe(sub);
  }

 private:
  void row(const char* key, const std::string& type, const std::string& def, const Spec& s);
  std::ostream& os_;
  std::string prefix_;
};

/// Loads a YAML file into a root config struct T (which must have describe()), reporting every issue.
/// Throws ConfigError (with file and line) on malformed YAML, unknown keys, wrong types, bad values.
template <class T>
T load_file(const std::string& file, Diagnostics& diag);

YAML::Node parse_yaml_file(const std::string& file);  // throws ConfigError on syntax errors / missing file

template <class T>
T load_file(const std::string& file, Diagnostics& diag) {
  YAML::Node root = parse_yaml_file(file);
  T out{};
  if (!root.IsMap()) {
    diag.error_at("(root)", Reader::line_of(root), Reader::scalar_text(root), "a YAML mapping at the top level");
    diag.throw_if_errors();
  }
  Reader r(root, "", diag);
  out.describe(r);
  r.finish();
  return out;
}

}  // namespace granulate::cfg
