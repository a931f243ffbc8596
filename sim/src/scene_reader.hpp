// Strict scene-key reader shared by the planar and the sphere scene parsers (units, ranges, keys).
#pragma once

#include <set>
#include <string>
#include <vector>

#include "toml.hpp"

namespace smatwin {

// Parse a scene's text and lay each `--set 'key = value'` override over it (an override may
// name a table the file lacks; a bad override is reported as "--set ...:1: ...").
TomlDoc ReadSceneDoc(const std::string& text, const std::string& path,
                     const std::vector<std::string>& overrides);

// The whole file; throws "PATH: cannot open scene file".
std::string ReadSceneFile(const std::string& path);

// Reads typed keys out of a TomlDoc. Every read marks its key used; CheckAllUsed() then
// refuses whatever is left, so a misspelt key is an error, never a silent default. Each
// failure throws std::runtime_error("file:line: key: what was expected").
class SceneReader {
 public:
  // tables: the table headers this kind of scene may have, listed in the unknown-table message.
  SceneReader(const TomlDoc& doc, std::vector<std::string> tables);

  [[noreturn]] void Fail(const std::string& key, const std::string& msg) const;
  const TomlValue* Get(const std::string& key);

  // A quantity with a unit ("45 mm") of dimension dim (see ParseQuantity), into [lo, hi] SI.
  void Quantity(const std::string& key, const std::string& dim, double* out, double lo = -1e300,
                double hi = 1e300);
  void Number(const std::string& key, double* out, double lo, double hi);
  void Integer(const std::string& key, int* out, int lo, int hi);
  void Bool(const std::string& key, bool* out);
  bool String(const std::string& key, std::string* out);  // false when the key is absent
  void QuantityArray(const std::string& key, const std::string& dim, std::vector<double>* out);
  void CheckAllUsed() const;

 private:
  const TomlDoc& doc_;
  std::vector<std::string> tables_;
  std::set<std::string> used_;
};

}  // namespace smatwin
