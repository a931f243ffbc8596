// smatwin replay: a board's recorded edges checked against the table's schedule, edge for edge,
// and fed to the twin to predict the motion they cause.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include "edges.hpp"
#include "json_out.hpp"
#include "scene.hpp"
#include "serve.hpp"
#include "sim.hpp"
#include "sphere/sphere_cli.hpp"

#ifndef SMATWIN_DEFAULT_SCENE
#define SMATWIN_DEFAULT_SCENE "sim/scenes/bf-crawl.toml"
#endif

namespace smatwin {

const char* kReplayUsage =
    "usage: smatwin replay --table T.bin --pattern NAME --edges FILE [--scene SCENE.toml]\n"
    "                      [--format auto|jsonl|csv|trace] [--start-tick N] [--end-tick N]\n"
    "                      [--duration \"10 s\"] [--set 'key = value'] [--json]\n"
    "  FILE: `smadrive record` output (JSON lines or CSV) or an sma_posix --trace;\n"
    "  exit 0 every edge matches the table's schedule, 3 an edge differs (the first is\n"
    "  reported), 1 bad input; see docs/twin-serve.md\n";

namespace {

constexpr int kExitMismatch = 3;

std::string EdgeJson(const Edge& e) {
  return "{\"tick\": " + std::to_string(e.tick) + ", \"channel\": " + std::to_string(e.channel) +
         ", \"level\": " + std::to_string(e.level) + "}";
}

uint32_t ParseTick(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  unsigned long long x = std::strtoull(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || x > 0xFFFFFFFFull)
    throw std::runtime_error("replay: " + flag + ": a tick number, not \"" + v + "\"");
  return static_cast<uint32_t>(x);
}

}  // namespace

int ReplayMain(const std::vector<std::string>& args) {
  std::string table_path, pattern, edges_path, scene_path = SMATWIN_DEFAULT_SCENE, format = "auto",
                                               duration;
  std::vector<std::string> sets;
  bool json = false, have_start = false, have_end = false;
  uint32_t start_opt = 0, end_opt = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& f = args[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= args.size()) throw std::runtime_error("replay: " + f + ": missing value");
      return args[++i];
    };
    if (f == "--table")
      table_path = val();
    else if (f == "--pattern")
      pattern = val();
    else if (f == "--edges")
      edges_path = val();
    else if (f == "--scene")
      scene_path = val();
    else if (f == "--format")
      format = val();
    else if (f == "--duration")
      duration = val();
    else if (f == "--set")
      sets.push_back(val());
    else if (f == "--json")
      json = true;
    else if (f == "--start-tick")
      start_opt = ParseTick(f, val()), have_start = true;
    else if (f == "--end-tick")
      end_opt = ParseTick(f, val()), have_end = true;
    else
      throw std::runtime_error("replay: unknown option " + f + "\n" + kReplayUsage);
  }
  if (table_path.empty() || pattern.empty() || edges_path.empty()) {
    std::fputs(kReplayUsage, stderr);
    std::fputs("smatwin replay: --table, --pattern and --edges are required\n", stderr);
    return 2;
  }

  // The table, validated as the board does (it is read in place: keep the bytes alive).
  std::ifstream tf(table_path, std::ios::binary);
  if (!tf) throw std::runtime_error(table_path + ": cannot open table file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(tf)),
                             std::istreambuf_iterator<char>());
  sma_table table{};
  sma_error err{};
  sma_err rc = sma_table_validate(&table, bytes.data(), static_cast<uint32_t>(bytes.size()), &err);
  if (rc != SMA_OK)
    throw std::runtime_error(table_path + ": table refused: " + sma_err_name(rc) + " (offset " +
                             std::to_string(err.offset) + ", pattern " +
                             std::to_string(err.pattern) + ", step " + std::to_string(err.step) +
                             ", channel " + std::to_string(err.channel) + ")");
  int pat = -1;
  std::string known;
  std::vector<std::string> names;
  for (int p = 0; p < table.pattern_count; ++p) {
    std::string n(sma_pattern_name(&table, static_cast<uint8_t>(p)));
    known += (p ? ", " : "") + n;
    if (n == pattern) pat = p;
  }
  if (pat < 0)
    throw std::runtime_error(table_path + ": no pattern \"" + pattern + "\" (table has: " + known +
                             ")");
  for (int c = 0; c < table.channel_count; ++c)
    names.emplace_back(sma_channel_name(&table, static_cast<uint8_t>(c)));
  char crc[16];
  std::snprintf(crc, sizeof crc, "0x%08X", table.crc);

  Recording rec = ReadRecording(edges_path, format);
  std::vector<std::string> warnings;
  if (!rec.table_crc.empty() && rec.table_crc != crc)
    throw std::runtime_error(edges_path + ": recorded with table " + rec.table_crc + ", not " +
                             table_path + " (" + crc + ")");
  if (!rec.pattern.empty() && rec.pattern != pattern && rec.pattern != std::to_string(pat))
    throw std::runtime_error(edges_path + ": recorded pattern \"" + rec.pattern + "\", not \"" +
                             pattern + "\"");
  if (rec.channels >= 0 && rec.channels != table.channel_count)
    throw std::runtime_error(edges_path + ": a " + std::to_string(rec.channels) +
                             "-channel board, the table has " +
                             std::to_string(table.channel_count));
  if (rec.lost > 0)
    throw std::runtime_error(edges_path + ": the board dropped " + std::to_string(rec.lost) +
                             " telemetry events (LOST): the recording is incomplete, record "
                             "again (fewer channels or a slower pattern)");
  for (const Edge& e : rec.edges)
    if (e.channel >= table.channel_count)
      throw std::runtime_error(edges_path + ": edge on channel " + std::to_string(e.channel) +
                               ", the table has " + std::to_string(table.channel_count));
  if (rec.ignored_after_end)
    warnings.push_back(std::to_string(rec.ignored_after_end) +
                       " edges after the run ended were not compared");

  // Where the run starts: the RUN event's boundary tick; for a trace, --start-tick or the
  // first edge aligned with the schedule's first edge.
  uint32_t start = 0;
  std::string start_from;
  if (have_start) {
    start = start_opt, start_from = "option";
  } else if (rec.has_start) {
    start = rec.start_tick, start_from = "run event";
  } else {
    // The first edge of the schedule lies within the pattern's first repetition.
    uint32_t rep = table.pwm_period_ticks;
    for (int k = 0; k < table.patterns[pat].step_count; ++k)
      rep += sma_step_duration(&table, static_cast<uint16_t>(table.patterns[pat].first_step + k));
    std::vector<Edge> probe = ScheduleEdges(table, pat, 0, rep);
    if (rec.edges.empty() || probe.empty())
      throw std::runtime_error(edges_path +
                               ": no edges and no run event: nothing to align; "
                               "give --start-tick");
    uint32_t first = rec.edges.front().tick;
    for (const Edge& e : rec.edges) first = std::min(first, e.tick);
    if (first < probe.front().tick)
      throw std::runtime_error(edges_path + ": the first edge (tick " + std::to_string(first) +
                               ") is earlier than the schedule allows; give --start-tick");
    start = first - probe.front().tick, start_from = "first edge";
  }
  // Where it ends: the RUN ended event, --end-tick, or the last tick recorded.
  uint32_t end = rec.last_tick;
  EndMode mode = EndMode::kEither;
  if (have_end) {
    end = end_opt;
  } else if (rec.has_end) {
    end = rec.end_tick;
    mode = rec.end_cause == 0 ? EndMode::kNatural : EndMode::kCut;
  }
  if (end < start) end = start;

  std::vector<std::string> notes;
  std::vector<Edge> expected = ScheduleEdges(table, pat, start, end, &notes);
  EdgeDiff d = CompareEdges(expected, rec.edges, end, mode, table.channel_count);
  size_t seen_n = 0;
  for (const Edge& e : rec.edges) seen_n += e.tick <= end;
  const size_t exp_n = d.expected_count;

  // The motion the recorded edges cause: the robot settles, then each channel is driven at
  // the level the recording gives from the run's start on.
  // A sphere scene ([robot] kind = "sphere") predicts the spherical robot's motion instead.
  const bool is_sphere = sphere::IsSphereSceneFile(scene_path, sets);
  SceneDef sc;
  sphere::SphereScene ssc;
  if (is_sphere) {
    ssc = sphere::LoadSphereScene(scene_path, sets);
    sc.name = ssc.name;
    sc.path = ssc.path;
  } else {
    sc = LoadScene(scene_path, sets);
  }
  const double tick_s = table.tick_us * 1e-6;
  uint64_t span = end - start;
  if (!duration.empty()) {
    bool ok = false;
    double dur = ParseQuantity(duration, "time", &ok);
    if (!ok || dur < 0)
      throw std::runtime_error("replay: --duration: a time like \"10 s\", not \"" + duration +
                               "\"");
    span = static_cast<uint64_t>(std::llround(dur / tick_s));
  }
  std::vector<bool> driven(table.channel_count, false);
  const sma_pattern& pp = table.patterns[pat];
  for (int s = 0; s < pp.step_count; ++s)
    for (int c = 0; c < table.channel_count; ++c)
      if (sma_step_duty(&table, static_cast<uint16_t>(pp.first_step + s), static_cast<uint8_t>(c)))
        driven[c] = true;
  std::vector<Edge> drive = rec.edges;
  std::stable_sort(drive.begin(), drive.end(),
                   [](const Edge& a, const Edge& b) { return a.tick < b.tick; });
  auto play = [&](auto& sim) {  // the planar or the spherical simulator
    sim.Begin(false);
    std::array<double, SMA_MAX_CHANNELS> on{};
    const uint64_t stop = start + span;
    uint64_t t = start;
    size_t k = 0;
    while (k < drive.size() && drive[k].tick <= start) {  // levels at the start boundary
      on[drive[k].channel] = drive[k].level;
      ++k;
    }
    while (t < stop) {
      uint64_t next = k < drive.size() ? std::min<uint64_t>(drive[k].tick, stop) : stop;
      if (next > t) sim.Advance((next - t) * tick_s, on, false);
      t = next;
      while (k < drive.size() && drive[k].tick == t) {
        on[drive[k].channel] = drive[k].level;
        ++k;
      }
    }
  };
  RunResult r;
  if (is_sphere) {
    sphere::SphereSimulator sim(ssc, names, driven);
    play(sim);
    r = sphere::ToPlanarResult(sim.Finish());  // com_*[1] is the height z
  } else {
    Simulator sim(sc, names, driven);
    play(sim);
    r = sim.Finish();
  }
  for (const std::string& n : notes) warnings.push_back(n);
  for (const std::string& w : r.warnings) warnings.push_back(w);

  if (!d.match)
    std::fprintf(stderr, "smatwin replay: %s: %s\n", edges_path.c_str(), d.Message().c_str());
  // How the recording ended, as compared: "cut" (everything high fell at the end tick: stop,
  // fault, the process exiting) or "natural".
  const char* mode_name = d.cut ? "cut" : "natural";
  if (json) {
    std::ostringstream o;
    auto metric = [&](double x) { return r.valid ? JsonNum(x) : std::string("null"); };
    o << "{\"scene\": " << JsonStr(sc.name.empty() ? sc.path : sc.name)
      << ", \"table\": " << JsonStr(table_path) << ", \"pattern\": " << JsonStr(pattern)
      << ", \"table_crc\": \"" << crc << "\", \"edges\": " << JsonStr(edges_path)
      << ", \"format\": " << JsonStr(rec.format) << ", \"board\": " << JsonStr(rec.board)
      << ", \"start_tick\": " << start << ", \"start_from\": " << JsonStr(start_from)
      << ", \"end_tick\": " << end << ", \"end\": " << JsonStr(mode_name)
      << ", \"match\": " << (d.match ? "true" : "false") << ", \"edges_seen\": " << seen_n
      << ", \"edges_expected\": " << exp_n << ", \"edges_matched\": " << d.compared;
    if (d.match) {
      o << ", \"first_mismatch\": null";
    } else {
      o << ", \"first_mismatch\": {\"index\": " << d.index
        << ", \"expected\": " << (d.has_expected ? EdgeJson(d.expected) : "null")
        << ", \"seen\": " << (d.has_seen ? EdgeJson(d.seen) : "null")
        << ", \"message\": " << JsonStr(d.Message()) << "}";
    }
    o << ", \"valid\": " << (r.valid ? "true" : "false")
      << ", \"distance_mm\": " << metric(r.distance_mm) << ", \"climb_mm\": " << metric(r.climb_mm)
      << ", \"rise_mm\": " << metric(r.rise_mm)
      << ", \"jump_height_mm\": " << metric(r.jump_height_mm)
      << ", \"clearance_mm\": " << metric(r.clearance_mm) << ", \"sim_s\": " << JsonNum(r.sim_s)
      << ", \"wall_s\": " << JsonNum(r.wall_s) << ", \"steps\": " << r.steps
      << ", \"com_start_mm\": [" << JsonNum(1e3 * r.com_start[0]) << ", "
      << JsonNum(1e3 * r.com_start[1]) << "], \"com_end_mm\": [" << JsonNum(1e3 * r.com_end[0])
      << ", " << JsonNum(1e3 * r.com_end[1])
      << "], \"max_coil_force_mN\": " << JsonNum(r.max_coil_force_mN) << ", \"warnings\": [";
    for (size_t i = 0; i < warnings.size(); ++i) o << (i ? ", " : "") << JsonStr(warnings[i]);
    o << "]}";
    std::printf("%s\n", o.str().c_str());
  } else {
    std::printf("%s: %zu edges from tick %u (%s) to %u: %s\n", edges_path.c_str(), seen_n, start,
                start_from.c_str(), end,
                d.match ? "every edge matches the table's schedule" : d.Message().c_str());
    std::printf("predicted: distance %.1f mm, jump height %.1f mm in %.2f s%s\n", r.distance_mm,
                r.jump_height_mm, r.sim_s, r.valid ? "" : " (not valid)");
    for (const std::string& w : warnings) std::printf("warning: %s\n", w.c_str());
  }
  return d.match ? 0 : kExitMismatch;
}

}  // namespace smatwin
