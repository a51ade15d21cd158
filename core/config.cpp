#include "granulate/config.hpp"
#include "granulate/errors.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace granulate::cfg {

std::string format_number(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string format_vec3(const Vec3& v) {
  std::string s("[");
  s.append(format_number(v.x)).append(", ").append(format_number(v.y)).append(", ").append(format_number(v.z)).append("]");
  return s;
}

std::string Range::describe() const {
  const bool has_lo = !std::isinf(lo), has_hi = !std::isinf(hi);
  if (has_lo && has_hi)
    return std::string("in ") + (lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) + (hi_open ? ")" : "]");
  if (has_lo) return std::string(lo_open ? "> " : ">= ") + format_number(lo);
  if (has_hi) return std::string(hi_open ? "< " : "<= ") + format_number(hi);
  return "any";
}

std::string Issue::str() const {
  std::ostringstream os;
  os << file;
  if (line > 0) os << ":" << line;
  os << ": key '" << path << "'";
  if (!value.empty()) os << ": value '" << clip(value) << "'";
  os << ": expected " << expected;
  return os.str();
}

static std::string join_issues(const std::vector<Issue>& issues) {
  std::string s = "invalid configuration (" + std::to_string(issues.size()) + (issues.size() == 1 ? " error)" : " errors)");
  for (const auto& i : issues) s += "\n  " + i.str();
  return s;
}

ConfigError::ConfigError(std::vector<Issue> issues) : std::runtime_error(join_issues(issues)), issues_(std::move(issues)) {}

int Locations::line(const std::string& path) const {
  std::string p = path;
  while (true) {
    auto it = lines_.find(p);
    if (it != lines_.end()) return it->second;
    const auto cut = p.find_last_of(".[");
    if (cut == std::string::npos) return 0;
    p = p.substr(0, cut);
  }
}

void Diagnostics::error(const std::string& path, const std::string& value, const std::string& expected) {
  error_at(path, loc_->line(path), value, expected);
}
void Diagnostics::error_at(const std::string& path, int line, const std::string& value, const std::string& expected) {
  issues_.push_back(Issue{file_, line, path, value, expected});
}

std::string join_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

std::string Reader::scalar_text(const YAML::Node& n) {
  if (!n) return "";
  if (n.IsScalar()) return n.Scalar();
  if (n.IsNull()) return "null";
  if (n.IsSequence()) return "(a list)";
  if (n.IsMap()) return "(a mapping)";
  return "";
}

YAML::Node Reader::child(const char* key, const Spec& s) {
  seen_.emplace_back(key);
  const YAML::Node& cnode = node_;  // const lookup: never inserts the key
  YAML::Node n = cnode[key];
  const std::string p = join_path(path_, key);
  if (!n) {
    if (s.required_) diag_.error_at(p, line_of(node_), "", "this key to be given (" + s.doc + ")");
    return n;  // undefined: tests false
  }
  diag_.locations().set(p, line_of(n));
  return n;
}

void Reader::type_error(const char* key, const YAML::Node& n, const std::string& expected) {
  diag_.error_at(join_path(path_, key), line_of(n), scalar_text(n), expected);
}

static std::string expectation(const Spec& s, const std::string& what) {
  std::string e = what;
  if (!s.range.unbounded()) e.append(" ").append(s.range.describe());
  if (!s.unit_.empty()) e.append(" (").append(s.unit_).append(")");
  return e;
}

bool Reader::parse_double(const char* key, const YAML::Node& n, const Spec& s, double& out) {
  if (!n.IsScalar()) { type_error(key, n, expectation(s, "a number")); return false; }
  const std::string& t = n.Scalar();
  double v = 0;
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (b != e && *b == '+') ++b;
  auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e || !std::isfinite(v)) { type_error(key, n, expectation(s, "a finite number")); return false; }
  if (!s.range.contains(v)) { type_error(key, n, expectation(s, "a number")); return false; }
  out = v;
  return true;
}

void Reader::num(const char* key, double& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  parse_double(key, n, s, x);
}

void Reader::auto_num(const char* key, AutoNumber& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  if (n.IsScalar() && n.Scalar() == "auto") { x.reset(); return; }
  double v = 0;
  if (!n.IsScalar()) return type_error(key, n, expectation(s, "`auto` or a number"));
  if (parse_double(key, n, s, v)) x = v;
}

void Reader::integer(const char* key, long long& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  if (!n.IsScalar()) return type_error(key, n, expectation(s, "an integer"));
  const std::string& t = n.Scalar();
  long long v = 0;
  auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  if (r.ec != std::errc() || r.ptr != t.data() + t.size()) return type_error(key, n, expectation(s, "an integer"));
  if (!s.range.contains(static_cast<double>(v))) return type_error(key, n, expectation(s, "an integer"));
  x = v;
}

void Reader::flag(const char* key, bool& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  if (n.IsScalar() && (n.Scalar() == "true" || n.Scalar() == "false")) { x = n.Scalar() == "true"; return; }
  type_error(key, n, "true or false");
}

void Reader::text(const char* key, std::string& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  if (!n.IsScalar()) return type_error(key, n, "a string");
  x = n.Scalar();
}

void Reader::choice(const char* key, std::string& x, const std::vector<std::string>& options, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  std::string all;
  for (const auto& o : options) all += (all.empty() ? "" : ", ") + o;
  if (!n.IsScalar() || std::find(options.begin(), options.end(), n.Scalar()) == options.end())
    return type_error(key, n, "one of: " + all);
  x = n.Scalar();
}

void Reader::vec3(const char* key, Vec3& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  if (!n.IsSequence() || n.size() != 3) return type_error(key, n, expectation(s, "a list of 3 numbers [x, y, z]"));
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    const std::string k = std::string(key) + "[" + std::to_string(i) + "]";
    double c = 0;
    if (!parse_double(k.c_str(), n[i], s, c)) return;
    v[i] = c;
  }
  x = v;
}

void Reader::num_list(const char* key, std::vector<double>& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  if (!n.IsSequence()) return type_error(key, n, expectation(s, "a list of numbers"));
  std::vector<double> out(n.size());
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string k = std::string(key) + "[" + std::to_string(i) + "]";
    if (!parse_double(k.c_str(), n[i], s, out[i])) return;
  }
  x = std::move(out);
}

void Reader::str_list(const char* key, std::vector<std::string>& x, const Spec& s) {
  YAML::Node n = child(key, s);
  if (!n) return;
  if (!n.IsSequence()) return type_error(key, n, "a list of strings");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) return type_error(key, n[i], "a list of strings");
    out.push_back(n[i].Scalar());
  }
  x = std::move(out);
}

void Reader::finish() {
  if (!node_.IsMap()) return;
  std::string known;
  for (const auto& k : seen_) known += (known.empty() ? "" : ", ") + k;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string k = it->first.IsScalar() ? it->first.Scalar() : "?";
    if (std::find(seen_.begin(), seen_.end(), k) == seen_.end())
      diag_.error_at(join_path(path_, k), line_of(it->first), "", "a known key here (unknown key; known keys: " + known + ")");
  }
}

void DocWriter::choice(const char* key, std::string& x, const std::vector<std::string>& options, const Spec& s) {
  std::string all;
  for (const auto& o : options) all += (all.empty() ? "" : ", ") + ("`" + o + "`");
  Spec s2 = s;
  s2.doc += " One of " + all + ".";
  row(key, "string", "`" + x + "`", s2);
}

void DocWriter::row(const char* key, const std::string& type, const std::string& def, const Spec& s) {
  os_ << "| `" << join_path(prefix_, key) << "` | " << type << " | " << (s.unit_.empty() ? "" : s.unit_) << " | "
      << (s.required_ ? "**required**" : def) << " | " << (s.range.unbounded() ? "" : s.range.describe()) << " | " << s.doc
      << " |\n";
}

namespace {
// yaml-cpp keeps every pair of a mapping, and a lookup finds the first: a key given twice would silently
// ignore the second value. Every mapping, at every depth, is checked here.
void find_duplicates(const YAML::Node& n, const std::string& path, const std::string& file, std::vector<Issue>& out) {
  if (n.IsMap()) {
    std::map<std::string, int> first;
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = it->first.IsScalar() ? it->first.Scalar() : "?";
      const int line = Reader::line_of(it->first);
      auto [pos, fresh] = first.emplace(k, line);
      if (!fresh)
        out.push_back(Issue{file, line, join_path(path, k), "", "each key once per section (also given at line " + std::to_string(pos->second) + ")"});
      find_duplicates(it->second, join_path(path, k), file, out);
    }
  } else if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i) find_duplicates(n[i], path + "[" + std::to_string(i) + "]", file, out);
  }
}
}  // namespace

YAML::Node parse_yaml_file(const std::string& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    throw ConfigError({Issue{file, 0, "(file)", "", "a YAML file (this is a folder)"}});
  std::ifstream in(file);
  if (!in) throw ConfigError({Issue{file, 0, "(file)", "", "a readable YAML file (cannot open it)"}});
  std::vector<YAML::Node> docs;
  try {
    docs = YAML::LoadAll(in);
  } catch (const YAML::Exception& e) {  // ParserException and every other yaml-cpp error
    throw ConfigError({Issue{file, e.mark.line + 1, "(syntax)", "", "valid YAML: " + e.msg}});
  }
  if (in.bad()) throw ConfigError({Issue{file, 0, "(file)", "", "a readable YAML file (read error)"}});
  if (docs.size() > 1)
    throw ConfigError({Issue{file, Reader::line_of(docs[1]), "(document 2)", "", "one YAML document per file (a second one starts here, after '---')"}});
  YAML::Node root = docs.empty() ? YAML::Node() : docs[0];
  std::vector<Issue> dups;
  find_duplicates(root, "", file, dups);
  if (!dups.empty()) throw ConfigError(std::move(dups));
  return root;
}

}  // namespace granulate::cfg
