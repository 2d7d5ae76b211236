#pragma once
// A JSON value together with its JSON pointer and the file it came from, so
// that every access can fail with IoError(file, pointer, problem). Objects are
// read with Keys({...}) first, which rejects keys that are not listed (the
// scene format allows no unknown keys; "comment" is allowed everywhere).
#include <cmath>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "respira/data_io/error.h"

namespace respira::data_io::strict_json {

using Json = nlohmann::json;

// RFC 6901 escaping of one reference token.
inline std::string EscapePointerToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

// JSON parsing that rejects duplicate keys (nlohmann keeps the last one
// silently, which would hide a typo-level mistake in a parameter file).
inline Json ParseJson(const std::string& text, const std::string& name) {
  std::vector<std::set<std::string>> keys;
  std::string duplicate;
  auto callback = [&](int /*depth*/, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start: keys.emplace_back(); break;
      case Json::parse_event_t::object_end:
        if (!keys.empty()) keys.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!keys.empty() && !keys.back().insert(parsed.get<std::string>()).second && duplicate.empty())
          duplicate = parsed.get<std::string>();
        break;
      default: break;
    }
    return true;
  };
  Json j;
  try {
    j = Json::parse(text, callback);
  } catch (const Json::exception& e) {
    std::string what = e.what();
    // Drop nlohmann's "[json.exception.parse_error.101] " tag.
    if (!what.empty() && what[0] == '[') {
      const size_t close = what.find("] ");
      if (close != std::string::npos) what = what.substr(close + 2);
    }
    throw IoError(name, "", "invalid JSON: " + what);
  }
  if (!duplicate.empty())
    throw IoError(name, "", "duplicate key \"" + duplicate + "\" in an object (which one is meant?)");
  return j;
}

class Node {
 public:
  Node(const Json& j, std::string pointer, const std::string* file)
      : j_(&j), pointer_(std::move(pointer)), file_(file) {}

  const Json& json() const { return *j_; }
  const std::string& pointer() const { return pointer_; }
  const std::string& file() const { return *file_; }
  // The pointer as shown in messages: "(top level)" for the root.
  std::string where() const { return pointer_.empty() ? std::string("(top level)") : pointer_; }

  [[noreturn]] void Fail(const std::string& problem) const { throw IoError(*file_, where(), problem); }

  bool is_object() const { return j_->is_object(); }
  bool is_array() const { return j_->is_array(); }
  bool is_string() const { return j_->is_string(); }
  bool is_number() const { return j_->is_number(); }

  // ---- objects
  void ExpectObject() const {
    if (!j_->is_object()) Fail(std::string("expected an object, got ") + j_->type_name());
  }
  // Requires an object and rejects keys not in `allowed` (plus "comment").
  void Keys(std::initializer_list<const char*> allowed) const {
    ExpectObject();
    for (auto it = j_->begin(); it != j_->end(); ++it) {
      bool ok = it.key() == "comment";
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        Child(it.key()).Fail("unknown key \"" + it.key() + "\" (allowed here: " + list + ")");
      }
    }
  }
  bool Has(const std::string& key) const { return j_->is_object() && j_->contains(key); }
  Node Child(const std::string& key) const {
    return Node((*j_)[key], pointer_ + "/" + EscapePointerToken(key), file_);
  }
  Node Required(const std::string& key) const {
    ExpectObject();
    if (!j_->contains(key)) Fail("missing required key \"" + key + "\"");
    return Child(key);
  }
  std::optional<Node> Optional(const std::string& key) const {
    ExpectObject();
    if (!j_->contains(key)) return std::nullopt;
    return Child(key);
  }

  // ---- arrays
  size_t ArraySize() const {
    if (!j_->is_array()) Fail(std::string("expected an array, got ") + j_->type_name());
    return j_->size();
  }
  Node At(size_t i) const { return Node((*j_)[i], pointer_ + "/" + std::to_string(i), file_); }

  // ---- scalars
  double Number() const {
    if (!j_->is_number()) Fail(std::string("expected a number, got ") + j_->type_name());
    const double v = j_->get<double>();
    if (!std::isfinite(v)) Fail("expected a finite number");
    return v;
  }
  double Positive() const {
    const double v = Number();
    if (!(v > 0)) Fail("expected a positive number, got " + Format(v));
    return v;
  }
  double NonNegative() const {
    const double v = Number();
    if (!(v >= 0)) Fail("expected a number >= 0, got " + Format(v));
    return v;
  }
  long long Integer(long long min_value, long long max_value) const {
    if (!j_->is_number()) Fail(std::string("expected an integer, got ") + j_->type_name());
    long long v = 0;
    if (j_->is_number_integer()) {
      if (j_->is_number_unsigned() && j_->get<unsigned long long>() > static_cast<unsigned long long>(max_value))
        Fail("integer " + std::to_string(j_->get<unsigned long long>()) + " out of range " +
             std::to_string(min_value) + ".." + std::to_string(max_value));
      v = j_->get<long long>();
    } else {
      const double d = j_->get<double>();
      if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 9e15) Fail("expected an integer, got " + Format(d));
      v = static_cast<long long>(d);
    }
    if (v < min_value || v > max_value)
      Fail("integer " + std::to_string(v) + " out of range " + std::to_string(min_value) + ".." +
           std::to_string(max_value));
    return v;
  }
  bool Bool() const {
    if (!j_->is_boolean()) Fail(std::string("expected true or false, got ") + j_->type_name());
    return j_->get<bool>();
  }
  std::string String() const {
    if (!j_->is_string()) Fail(std::string("expected a string, got ") + j_->type_name());
    return j_->get<std::string>();
  }
  Eigen::Vector3d Vector3() const {
    if (!j_->is_array() || j_->size() != 3)
      Fail(j_->is_array() ? "expected an array of 3 numbers, got " + std::to_string(j_->size()) + " element(s)"
                          : std::string("expected an array of 3 numbers, got ") + j_->type_name());
    return Eigen::Vector3d(At(0).Number(), At(1).Number(), At(2).Number());
  }

  static std::string Format(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
  }

 private:
  const Json* j_;
  std::string pointer_;
  const std::string* file_;
};

// The header every respira file format opens with: "format" must be `format`,
// "version" must be `version` (a file of another version is refused rather
// than half-read), and an optional "description" must be a string. The
// caller lists the keys it allows (Keys) before calling this.
inline void CheckFormatHeader(const Node& root, const std::string& format, int version) {
  const Node f = root.Required("format");
  if (f.String() != format) f.Fail("expected \"" + format + "\", got \"" + f.String() + "\"");
  const Node v = root.Required("version");
  const long long got = v.Integer(0, 1 << 30);
  if (got != version)
    v.Fail("unsupported version " + std::to_string(got) + " (this respira reads version " + std::to_string(version) +
           ")");
  if (auto d = root.Optional("description")) d->String();
}

}  // namespace respira::data_io::strict_json
