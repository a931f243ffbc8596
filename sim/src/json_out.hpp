// JSON text for the twin's CLIs (run, replay, the sphere's run): strings, numbers, arrays.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace smatwin {

// A JSON string: quotes and backslashes escaped, a newline as \n, other control bytes as
// spaces (scene names and warnings are single lines; nothing else needs more).
inline std::string JsonStr(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\')
      o += '\\', o += c;
    else if (c == '\n')
      o += "\\n";
    else if (static_cast<unsigned char>(c) < 0x20)
      o += ' ';
    else
      o += c;
  }
  return o + "\"";
}

// A number to 9 significant digits; a non-finite one (a failed metric) is null.
inline std::string JsonNum(double x) {
  if (!std::isfinite(x)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", x);
  return b;
}

inline std::string JsonArr(const double* v, size_t n, double scale = 1.0) {
  std::string o = "[";
  for (size_t i = 0; i < n; ++i) o += (i ? ", " : "") + JsonNum(v[i] * scale);
  return o + "]";
}

inline std::string JsonArr(const std::vector<double>& v, double scale = 1.0) {
  return JsonArr(v.data(), v.size(), scale);
}

}  // namespace smatwin
