// Test support: v1 table writer (spec docs/spec/pattern-table.md section 2), CRC from sma_core.
#include "table_writer.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>

extern "C" {
#include "sma/table.h"
}

namespace smatwin_test {
namespace {

void U8(std::vector<uint8_t>& b, uint32_t v) { b.push_back(static_cast<uint8_t>(v)); }
void U16(std::vector<uint8_t>& b, uint32_t v) { U8(b, v & 0xff), U8(b, (v >> 8) & 0xff); }
void U32(std::vector<uint8_t>& b, uint32_t v) { U16(b, v & 0xffff), U16(b, v >> 16); }
void Name(std::vector<uint8_t>& b, const std::string& s, size_t n) {
  for (size_t k = 0; k < n; ++k) U8(b, k < s.size() ? static_cast<uint8_t>(s[k]) : 0);
}

}  // namespace

std::vector<uint8_t> BuildTable(const std::string& names, const std::vector<Pattern>& patterns,
                                uint16_t tick_us, uint16_t pwm_ticks) {
  const uint32_t nc = static_cast<uint32_t>(names.size());
  uint32_t nsteps = 0;
  for (const Pattern& p : patterns) nsteps += static_cast<uint32_t>(p.steps.size());
  const uint32_t step_size = 4 + 2 * nc;
  const uint32_t total =
      32 + 40 + 12 * nc + 24 * static_cast<uint32_t>(patterns.size()) + step_size * nsteps + 4;
  std::vector<uint8_t> b;
  Name(b, "SMAT", 4);
  U16(b, 1), U16(b, 32), U32(b, total), U16(b, tick_us), U16(b, pwm_ticks);
  U8(b, nc), U8(b, 1), U8(b, static_cast<uint32_t>(patterns.size())), U8(b, nc);
  U16(b, nsteps), U16(b, 0), U32(b, 0), U32(b, 0);
  // Coil type "TEST": limits that a test pattern never reaches.
  Name(b, "TEST", 8);
  U16(b, 1000), U16(b, 0), U32(b, 0xF0000000u), U32(b, 0), U32(b, 4000000), U16(b, 1000);
  U16(b, 65535), U32(b, 0), U32(b, 1000000000u), U32(b, 0);
  for (uint32_t c = 0; c < nc; ++c) {
    Name(b, std::string(1, names[c]), 10);
    U8(b, 0), U8(b, 0);
  }
  uint32_t first = 0;
  for (const Pattern& p : patterns) {
    Name(b, p.name, 16);
    U16(b, first), U16(b, static_cast<uint32_t>(p.steps.size())), U16(b, p.repeat);
    U8(b, 0), U8(b, 0);
    first += static_cast<uint32_t>(p.steps.size());
  }
  for (const Pattern& p : patterns)
    for (const Step& s : p.steps) {
      U32(b, s.duration_ticks);
      for (uint32_t c = 0; c < nc; ++c) U16(b, c < s.duty.size() ? s.duty[c] : 0);
    }
  U32(b, sma_crc32(0, b.data(), b.size()));
  if (b.size() != total) throw std::logic_error("table writer: size mismatch");
  return b;
}

namespace {
uint32_t Ticks(double s) { return static_cast<uint32_t>(std::lround(s / 0.01)) * 100u; }
}  // namespace

Pattern ShiftPattern(const std::string& name, const std::string& base, double step_s,
                     const std::string& names, uint16_t duty) {
  const std::string ring = "ABCDEFGH";
  Pattern p;
  p.name = name;
  for (int k = 0; k < 8; ++k) {
    Step s;
    s.duration_ticks = Ticks(step_s);
    s.duty.assign(names.size(), 0);
    for (char c : base) {
      char shifted = ring[(ring.find(c) + k) % 8];
      s.duty[names.find(shifted)] = duty;
    }
    p.steps.push_back(s);
  }
  return p;
}

Pattern StepsPattern(const std::string& name, const std::vector<std::string>& on,
                     const std::vector<double>& durations_s, uint16_t repeat,
                     const std::string& names, uint16_t duty) {
  Pattern p;
  p.name = name;
  p.repeat = repeat;
  for (size_t k = 0; k < on.size(); ++k) {
    Step s;
    s.duration_ticks = Ticks(durations_s[k]);
    s.duty.assign(names.size(), 0);
    for (char c : on[k]) s.duty[names.find(c)] = duty;
    p.steps.push_back(s);
  }
  return p;
}

void WriteFile(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error(path + ": cannot write");
}

}  // namespace smatwin_test
