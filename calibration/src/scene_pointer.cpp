#include "scene_pointer.h"

namespace respira::calibration {
namespace {

std::string Escape(const std::string& key) {
  std::string out;
  for (char c : key) out += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
  return out;
}

std::string Unescape(const std::string& token) {
  std::string out;
  for (size_t i = 0; i < token.size(); ++i) {
    if (token[i] == '~' && i + 1 < token.size() && (token[i + 1] == '0' || token[i + 1] == '1')) {
      out += token[i + 1] == '0' ? '~' : '/';
      ++i;
    } else {
      out += token[i];
    }
  }
  return out;
}

bool IsIndex(const std::string& s) {
  if (s.empty() || s.size() > 9) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  return s == "0" || s[0] != '0';
}

// Appends the concrete pointers below `node` (at `here`) matching segs[i..];
// records the first reason a branch failed in *why.
void Resolve(const nlohmann::json& node, const std::vector<std::string>& segs, size_t i,
             const std::string& here, std::vector<std::string>* out, std::string* why) {
  auto fail = [&](const std::string& reason) {
    if (why->empty()) *why = reason;
  };
  if (i == segs.size()) {
    if (node.is_number())
      out->push_back(here);
    else
      fail((here.empty() ? std::string("(top level)") : here) + " is a " + node.type_name() +
           ", not a number");
    return;
  }
  const std::string& s = segs[i];
  const std::string at = here.empty() ? std::string("(top level)") : here;
  if (node.is_object()) {
    if (!node.contains(s)) return fail("no key \"" + s + "\" at " + at);
    Resolve(node[s], segs, i + 1, here + "/" + Escape(s), out, why);
  } else if (node.is_array()) {
    if (s == "*") {
      for (size_t k = 0; k < node.size(); ++k)
        Resolve(node[k], segs, i + 1, here + "/" + std::to_string(k), out, why);
      if (node.empty()) fail("empty array at " + at);
    } else if (s.rfind("name=", 0) == 0) {
      const std::string name = s.substr(5);
      for (size_t k = 0; k < node.size(); ++k)
        if (node[k].is_object() && node[k].contains("name") && node[k]["name"] == name)
          return Resolve(node[k], segs, i + 1, here + "/" + std::to_string(k), out, why);
      fail("no element with \"name\": \"" + name + "\" at " + at);
    } else if (IsIndex(s)) {
      const size_t k = std::stoul(s);
      if (k >= node.size()) return fail("index " + s + " out of range at " + at);
      Resolve(node[k], segs, i + 1, here + "/" + s, out, why);
    } else {
      fail("\"" + s + "\" is not an index, name=X or * at the array " + at);
    }
  } else {
    fail(at + " is a " + node.type_name() + ", which has no \"" + s + "\"");
  }
}

}  // namespace

std::vector<std::string> ResolvePointer(const nlohmann::json& scene, const std::string& pointer,
                                        std::string* why) {
  why->clear();
  std::vector<std::string> out;
  if (pointer.empty() || pointer[0] != '/') {
    *why = "a pointer starts with '/'";
    return out;
  }
  std::vector<std::string> segs;
  size_t pos = 1;
  while (true) {
    const size_t next = pointer.find('/', pos);
    segs.push_back(Unescape(pointer.substr(pos, next == std::string::npos ? std::string::npos : next - pos)));
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  Resolve(scene, segs, 0, "", &out, why);
  return out;
}

}  // namespace respira::calibration
