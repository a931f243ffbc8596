// Strict TOML-subset reader for scene files: tables, dotted headers, scalars and flat arrays.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace smatwin {

// One value of the subset. Arrays hold scalars only (no nested arrays, no inline tables).
struct TomlValue {
  enum class Kind { kString, kNumber, kBool, kArray };
  Kind kind = Kind::kString;
  std::string str;
  double num = 0.0;
  bool boolean = false;
  bool is_integer = false;
  std::vector<TomlValue> items;
  int line = 0;
};

// A parsed document: full key path ("options.dt") -> value. Keys are consumed by the
// scene reader; whatever is left over is reported as an unknown key.
class TomlDoc {
 public:
  std::string file;  // for messages
  std::map<std::string, TomlValue> values;
  std::vector<std::string> tables;  // table headers seen, in order
  // Keys whose value came from an override (smatwin --set, --dt, ...): key -> the override's
  // text, so that a message names it ("--set TEXT: key: ...", as the override's syntax errors
  // do), not a line of the file.
  std::map<std::string, std::string> overridden;

  bool has(const std::string& key) const { return values.count(key) != 0; }
};

// Parse text; throws std::runtime_error("file:line: message") on anything outside the subset.
TomlDoc ParseToml(const std::string& text, const std::string& file);

}  // namespace smatwin
