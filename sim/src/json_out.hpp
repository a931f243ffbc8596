// JSON text for the twin's CLIs (run, replay, the sphere's run): strings, numbers, arrays.
#pragma once

#include <algorithm>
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

// {"mean", "std" (sample), "min", "max"} of an ensemble's figures, or null when none is valid.
inline std::string JsonStats(const std::vector<double>& v) {
  if (v.empty()) return std::string("null");
  double mean = 0, mn = 1e300, mx = -1e300;
  for (double x : v) mean += x, mn = std::min(mn, x), mx = std::max(mx, x);
  mean /= v.size();
  double var = 0;
  for (double x : v) var += (x - mean) * (x - mean);
  const double sd = v.size() > 1 ? std::sqrt(var / (v.size() - 1)) : 0.0;
  return "{\"mean\": " + JsonNum(mean) + ", \"std\": " + JsonNum(sd) + ", \"min\": " + JsonNum(mn) +
         ", \"max\": " + JsonNum(mx) + "}";
}

// Member k of an ensemble of n: u spreads evenly over [-1, 1] (the start angle or yaw), w over
// the same values in a stride-7 order (the settle time), so that the two are not correlated.
struct EnsembleSpread {
  double u, w;
};
inline EnsembleSpread SpreadOf(int k, int n) {
  if (n <= 1) return {0.0, 0.0};
  return {2.0 * k / (n - 1) - 1.0, 2.0 * ((k * 7) % n) / (n - 1) - 1.0};
}

}  // namespace smatwin
