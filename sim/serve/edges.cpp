// Edge recordings, the table's schedule of edges and their comparison (smatwin replay).
#include "edges.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

extern "C" {
#include "sma/limits.h"
#include "sma/player.h"
}

namespace smatwin {
namespace {

[[noreturn]] void Fail(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

// One flat JSON object (the recorder's lines): key -> raw value text (strings unquoted).
std::map<std::string, std::string> ParseFlatJson(const std::string& s, const std::string& path,
                                                 int line) {
  std::map<std::string, std::string> out;
  size_t i = 0;
  auto ws = [&]() {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  };
  auto str = [&]() {
    std::string r;
    ++i;  // opening quote
    while (i < s.size() && s[i] != '"') {
      if (s[i] == '\\' && i + 1 < s.size()) ++i;
      r += s[i++];
    }
    if (i >= s.size()) Fail(path, line, "unterminated string");
    ++i;
    return r;
  };
  ws();
  if (i >= s.size() || s[i] != '{') Fail(path, line, "expected a JSON object");
  ++i;
  for (;;) {
    ws();
    if (i < s.size() && s[i] == '}') break;
    if (i >= s.size() || s[i] != '"') Fail(path, line, "expected a key");
    std::string k = str();
    ws();
    if (i >= s.size() || s[i] != ':') Fail(path, line, "expected ':' after \"" + k + "\"");
    ++i;
    ws();
    std::string v;
    if (i < s.size() && s[i] == '"') {
      v = str();
    } else if (i < s.size() && (s[i] == '{' || s[i] == '[')) {
      int depth = 0;  // nested values are kept as text (not used by replay)
      size_t b = i;
      do {
        if (s[i] == '{' || s[i] == '[') ++depth;
        if (s[i] == '}' || s[i] == ']') --depth;
        ++i;
      } while (i < s.size() && depth > 0);
      v = s.substr(b, i - b);
    } else {
      size_t b = i;
      while (i < s.size() && s[i] != ',' && s[i] != '}') ++i;
      v = s.substr(b, i - b);
      while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back()))) v.pop_back();
    }
    out[k] = v;
    ws();
    if (i < s.size() && s[i] == ',') {
      ++i;
      continue;
    }
    if (i < s.size() && s[i] == '}') break;
    Fail(path, line, "expected ',' or '}'");
  }
  return out;
}

long Int(const std::map<std::string, std::string>& o, const char* k, const std::string& path,
         int line) {
  auto it = o.find(k);
  if (it == o.end()) Fail(path, line, std::string("missing \"") + k + "\"");
  char* end = nullptr;
  long v = std::strtol(it->second.c_str(), &end, 10);
  if (end == it->second.c_str() || *end != '\0')
    Fail(path, line, std::string("\"") + k + "\" is not an integer: " + it->second);
  return v;
}

void AddEvent(Recording& r, const std::string& kind, long tick, long ch, long a, long b,
              const std::string& path, int line) {
  if (tick < 0 || tick > 0xFFFFFFFFL) Fail(path, line, "tick out of range");
  const uint32_t t = static_cast<uint32_t>(tick);
  if (kind == "lost") {
    r.lost += tick;  // a LOST event's tick field is the number of events dropped
    return;
  }
  r.last_tick = std::max(r.last_tick, t);
  if (kind == "edge") {
    if (ch < 0 || ch >= static_cast<long>(SMA_MAX_CHANNELS) || (a != 0 && a != 1))
      Fail(path, line, "edge with channel " + std::to_string(ch) + " level " + std::to_string(a));
    if (r.has_end) {
      ++r.ignored_after_end;
      return;
    }
    r.edges.push_back({t, static_cast<int>(ch), static_cast<int>(a)});
  } else if (kind == "run") {
    if (a == 1 && !r.has_start) {
      r.has_start = true;
      r.start_tick = t;
    } else if (a == 0 && r.has_start && !r.has_end) {
      r.has_end = true;
      r.end_tick = t;
      r.end_cause = static_cast<int>(b);
    }
  } else if (kind == "fault") {
    ++r.faults;
  }
}

}  // namespace

Recording ReadRecording(const std::string& path, const std::string& format) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open the edge recording");
  std::vector<std::string> lines;
  for (std::string l; std::getline(f, l);) lines.push_back(l);
  Recording r;
  std::string fmt = format;
  if (fmt == "auto") {
    fmt = "trace";
    for (const std::string& l : lines) {
      size_t k = l.find_first_not_of(" \t\r");
      if (k == std::string::npos) continue;
      if (l[k] == '{') fmt = "jsonl";
      if (l[k] == '#' || l.compare(k, 4, "seq,") == 0) fmt = "csv";
      break;
    }
  }
  if (fmt != "jsonl" && fmt != "csv" && fmt != "trace")
    throw std::runtime_error("--format: jsonl, csv, trace or auto, not " + format);
  r.format = fmt;
  bool header_seen = false;
  std::vector<std::string> cols;
  for (size_t n = 0; n < lines.size(); ++n) {
    const int line = static_cast<int>(n + 1);
    std::string l = lines[n];
    while (!l.empty() && (l.back() == '\r' || l.back() == ' ')) l.pop_back();
    if (l.find_first_not_of(" \t") == std::string::npos) continue;
    if (fmt == "jsonl") {
      auto o = ParseFlatJson(l, path, line);
      std::string type = o.count("type") ? o["type"] : "";
      if (type == "header") {
        if (o.count("format") && o["format"] != "smadrive-telemetry")
          Fail(path, line, "not a smadrive-telemetry recording (format " + o["format"] + ")");
        r.board = o.count("board") ? o["board"] : "";
        r.table_crc = o.count("table_crc") ? o["table_crc"] : "";
        r.pattern = o.count("pattern") && o["pattern"] != "null" ? o["pattern"] : "";
        if (o.count("channels")) r.channels = static_cast<int>(Int(o, "channels", path, line));
        header_seen = true;
        continue;
      }
      if (type != "event") continue;  // other line types are not ours to judge
      AddEvent(r, o.count("kind") ? o["kind"] : "", Int(o, "tick", path, line),
               Int(o, "channel", path, line), Int(o, "a", path, line), Int(o, "b", path, line),
               path, line);
    } else if (fmt == "csv") {
      if (l[0] == '#') {
        std::string kv = l.substr(1);
        size_t c = kv.find(": ");
        if (c == std::string::npos) continue;
        std::string k = kv.substr(kv.find_first_not_of(' ')), v = kv.substr(c + 2);
        k = k.substr(0, k.find(':'));
        if (k == "board") r.board = v;
        if (k == "table_crc") r.table_crc = v;
        if (k == "pattern" && v != "None") r.pattern = v;
        if (k == "channels") r.channels = std::atoi(v.c_str());
        header_seen = true;
        continue;
      }
      std::vector<std::string> cells;
      std::stringstream ss(l);
      for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
      if (cols.empty()) {
        cols = cells;
        for (const char* need : {"tick", "kind", "channel", "a", "b"})
          if (std::find(cols.begin(), cols.end(), need) == cols.end())
            Fail(path, line, std::string("CSV columns lack \"") + need + "\"");
        continue;
      }
      if (cells.size() != cols.size())
        Fail(
            path, line,
            std::to_string(cells.size()) + " cells, the header has " + std::to_string(cols.size()));
      std::map<std::string, std::string> o;
      for (size_t k = 0; k < cols.size(); ++k) o[cols[k]] = cells[k];
      AddEvent(r, o["kind"], Int(o, "tick", path, line), Int(o, "channel", path, line),
               Int(o, "a", path, line), Int(o, "b", path, line), path, line);
    } else {
      std::istringstream ss(l);
      long t, c, v;
      std::string extra;
      if (!(ss >> t >> c >> v) || (ss >> extra))
        Fail(path, line, "expected \"tick channel level\", got \"" + l + "\"");
      AddEvent(r, "edge", t, c, v, 0, path, line);
    }
  }
  (void)header_seen;
  return r;
}

std::vector<Edge> ScheduleEdges(const sma_table& t, int pattern, uint32_t start, uint32_t until,
                                std::vector<std::string>* notes) {
  std::vector<Edge> out;
  sma_player pl;
  sma_player_init(&pl, &t);
  if (sma_player_start(&pl, static_cast<uint8_t>(pattern)) != SMA_OK)
    throw std::runtime_error("no pattern " + std::to_string(pattern) + " in the table");
  sma_limits_state lim;
  sma_limits_reset(&lim, &t);
  const int n = t.channel_count;
  const uint32_t P = t.pwm_period_ticks;
  uint32_t levels = 0;
  bool running = true;
  for (uint64_t b = start; b <= until; b += P) {
    uint16_t prop[SMA_MAX_CHANNELS] = {0}, duty[SMA_MAX_CHANNELS] = {0};
    if (running && !sma_player_next_period(&pl, prop, nullptr)) running = false;
    if (!running) std::fill(prop, prop + SMA_MAX_CHANNELS, 0);
    sma_limits_verdict v = sma_limits_step(&lim, &t, prop, duty);
    bool fault = v.fault_mask != 0;
    if (fault) {
      if (notes)
        notes->push_back(std::string("the guard faults (") + sma_err_name(v.fault_code) +
                         ") at tick " + std::to_string(b) + ": all off, the run ends");
      std::fill(duty, duty + SMA_MAX_CHANNELS, 0);
    } else if (v.held_mask && notes) {
      notes->push_back("the guard holds channels 0x" + std::to_string(v.held_mask) + " at tick " +
                       std::to_string(b));
    }
    uint32_t hi[SMA_MAX_CHANNELS] = {0};
    for (int c = 0; c < n; ++c) hi[c] = sma_duty_hi_ticks(&t, duty[c]);
    // Boundary: every channel with hi > 0 high (no edge if it already was), the rest low.
    for (int c = 0; c < n; ++c) {
      const int want = hi[c] > 0 ? 1 : 0;
      if (((levels >> c) & 1u) != static_cast<uint32_t>(want))
        out.push_back({static_cast<uint32_t>(b), c, want});
      levels = want ? (levels | (1u << c)) : (levels & ~(1u << c));
    }
    // Falls inside the period, in tick order (hi < P only).
    std::vector<Edge> falls;
    for (int c = 0; c < n; ++c)
      if (hi[c] > 0 && hi[c] < P && b + hi[c] <= until) {
        falls.push_back({static_cast<uint32_t>(b + hi[c]), c, 0});
      }
    std::stable_sort(falls.begin(), falls.end(),
                     [](const Edge& x, const Edge& y) { return x.tick < y.tick; });
    for (const Edge& e : falls) {
      out.push_back(e);
      levels &= ~(1u << e.channel);
    }
    if (fault || (!running && levels == 0)) break;  // nothing more will be driven
  }
  return out;
}

std::string EdgeDiff::Message() const {
  if (match) return "every edge matches";
  auto one = [](const Edge& e) {
    return "tick " + std::to_string(e.tick) + " channel " + std::to_string(e.channel) + " level " +
           std::to_string(e.level);
  };
  std::string s = "first differing edge #" + std::to_string(index) + ": expected ";
  s += has_expected ? one(expected) : std::string("no edge");
  s += ", seen ";
  s += has_seen ? one(seen) : std::string("no edge");
  return s;
}

EdgeDiff CompareEdges(std::vector<Edge> expected, std::vector<Edge> seen, uint32_t end_tick,
                      EndMode mode, int channels) {
  auto order = [](std::vector<Edge>& v) {
    std::stable_sort(v.begin(), v.end(), [](const Edge& a, const Edge& b) {
      return a.tick != b.tick ? a.tick < b.tick : a.channel < b.channel;
    });
  };
  order(expected);
  order(seen);
  // Expected up to T; the cut variant adds a fall at T for every channel still high then.
  std::vector<Edge> natural, cut;
  uint32_t levels = 0;
  for (const Edge& e : expected) {
    if (e.tick > end_tick) break;
    natural.push_back(e);
    levels = e.level ? (levels | (1u << e.channel)) : (levels & ~(1u << e.channel));
  }
  cut = natural;
  for (int c = 0; c < channels; ++c)
    if ((levels >> c) & 1u) cut.push_back({end_tick, c, 0});
  order(cut);
  std::vector<Edge> upto;
  for (const Edge& e : seen)
    if (e.tick <= end_tick) upto.push_back(e);
  auto diff = [&](const std::vector<Edge>& want) {
    EdgeDiff d;
    d.expected_count = want.size();
    d.cut = &want == &cut;
    size_t i = 0;
    while (i < want.size() && i < upto.size() && want[i] == upto[i]) ++i;
    d.compared = i;
    if (i == want.size() && i == upto.size()) return d;
    d.match = false;
    d.index = i;
    d.has_expected = i < want.size();
    d.has_seen = i < upto.size();
    if (d.has_expected) d.expected = want[i];
    if (d.has_seen) d.seen = upto[i];
    return d;
  };
  if (mode == EndMode::kNatural) return diff(natural);
  if (mode == EndMode::kCut) return diff(cut);
  EdgeDiff a = diff(natural), b = diff(cut);
  if (a.match) return a;
  if (b.match) return b;
  return a.index >= b.index ? a : b;
}

}  // namespace smatwin
