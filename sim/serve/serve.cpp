// smatwin serve: the twin as a virtual board on a pty or TCP port, in deterministic virtual time.
#include "serve.hpp"

#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "link.hpp"
#include "scene.hpp"
#include "twin_board.hpp"
#include "sphere/sphere_scene.hpp"

#include <memory>

#ifndef SMATWIN_DEFAULT_SCENE
#define SMATWIN_DEFAULT_SCENE "sim/scenes/bf-crawl.toml"
#endif

namespace smatwin {

const char* kServeUsage =
    "usage: smatwin serve (--pty PATH | --tcp PORT) [--channels 9|22] [--scene SCENE.toml]\n"
    "                     [--flash FILE] [--motion-interval \"10 ms\"] [--trace FILE]\n"
    "                     [--set 'key = value'] [--exit-after-ticks N] [--speed X]\n"
    "  the twin as a virtual board (\"smatwin-9\"/\"smatwin-22\") speaking the board protocol;\n"
    "  the scene's robot (default " SMATWIN_DEFAULT_SCENE
    ", its drive table is ignored)\n"
    "  moves under the coils the firmware drives; see docs/twin-serve.md\n";

namespace {

volatile sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

}  // namespace

int ServeMain(const std::vector<std::string>& args) {
  std::string pty, scene_path = SMATWIN_DEFAULT_SCENE, motion = "10 ms";
  double speed = 0;  // board time at most this many times the wall clock (0: unlimited)
  int tcp = -1;
  unsigned long long exit_after = 0;
  std::vector<std::string> sets;
  TwinBoardOptions opt;
  bool channels_given = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& f = args[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= args.size()) throw std::runtime_error("serve: " + f + ": missing value");
      return args[++i];
    };
    if (f == "--pty") {
      pty = val();
    } else if (f == "--tcp") {
      std::string v = val();
      char* end = nullptr;
      long p = std::strtol(v.c_str(), &end, 10);
      if (*end != '\0' || p < 1 || p > 65535)
        throw std::runtime_error("serve: --tcp: a port 1..65535, not \"" + v + "\"");
      tcp = static_cast<int>(p);
    } else if (f == "--channels") {
      opt.channels = std::atoi(val().c_str());
      channels_given = true;
    } else if (f == "--scene") {
      scene_path = val();
    } else if (f == "--flash") {
      opt.flash = val();
    } else if (f == "--trace") {
      opt.trace = val();
    } else if (f == "--motion-interval") {
      motion = val();
    } else if (f == "--set") {
      sets.push_back(val());
    } else if (f == "--speed") {
      std::string v = val();
      char* end = nullptr;
      speed = std::strtod(v.c_str(), &end);
      if (*end != '\0' || !(speed > 0))
        throw std::runtime_error("serve: --speed: a factor > 0 (1 = real time), not \"" + v + "\"");
    } else if (f == "--exit-after-ticks") {
      exit_after = std::strtoull(val().c_str(), nullptr, 10);
    } else {
      throw std::runtime_error("serve: unknown option " + f + "\n" + kServeUsage);
    }
  }
  if (pty.empty() == (tcp < 0)) {
    std::fputs(kServeUsage, stderr);
    std::fputs("smatwin serve: give exactly one of --pty PATH and --tcp PORT\n", stderr);
    return 2;
  }
  bool ok = false;
  double motion_s = ParseQuantity(motion, "time", &ok);
  if (!ok || motion_s < 0)
    throw std::runtime_error("serve: --motion-interval: a time like \"10 ms\" (0: off), not \"" +
                             motion + "\"");
  // A sphere scene ([robot] kind = "sphere") makes a 22-channel board driving the sphere.
  SceneDef scene;
  std::unique_ptr<sphere::SphereScene> sph;
  if (sphere::IsSphereSceneFile(scene_path, sets)) {
    sph = std::make_unique<sphere::SphereScene>(sphere::LoadSphereScene(scene_path, sets));
    if (!channels_given) opt.channels = 22;
  } else {
    scene = LoadScene(scene_path, sets);
  }
  opt.motion_ticks = static_cast<uint32_t>(motion_s / 100e-6 + 0.5);
  if (motion_s > 0 && opt.motion_ticks == 0) opt.motion_ticks = 1;

  TwinBoard b(scene, opt, sph.get());
  SerialLink link;
  if (!pty.empty())
    link.OpenPty(pty);
  else
    link.ListenTcp(tcp);
  signal(SIGTERM, OnSignal);
  signal(SIGINT, OnSignal);
  signal(SIGPIPE, SIG_IGN);
  std::fprintf(stderr,
               "smatwin serve: board %s, %u channels, active slot %d, crc 0x%08X, scene %s, "
               "virtual time, %s %s\n",
               b.board().name, b.board().channel_count,
               b.fw().store.active == SMA_STORE_NONE ? -1 : static_cast<int>(b.fw().store.active),
               b.fw().have_table ? static_cast<unsigned>(b.fw().table.crc) : 0u, scene_path.c_str(),
               pty.empty() ? "tcp" : "pty",
               pty.empty() ? std::to_string(tcp).c_str() : pty.c_str());
  std::printf("READY\n");
  std::fflush(stdout);

  // Virtual time, as sma_posix --virtual-time: one tick per pass, except that time stands
  // still while output is pending (nothing is ever dropped) and while the board is idle with
  // nothing received (the host's think time costs no board time).
  // With --speed, board time is also paced by the wall clock (never more than `speed` ticks'
  // worth ahead of it), counted from the last moment time stood still.
  using Clock = std::chrono::steady_clock;
  const double tick_s = b.board().tick_us * 1e-6;
  Clock::time_point anchor = Clock::now();
  uint64_t paced = 0;  // ticks since the anchor
  while (!g_stop) {
    link.Pump(b);
    b.Poll();
    link.Pump(b);
    if (exit_after != 0 && b.now() >= exit_after) break;
    if (b.OutputPending() || b.TxUsed() > 4096) {
      link.Wait(b.TxUsed() > 4096 ? 50 : 0, true);
      anchor = Clock::now(), paced = 0;
      continue;
    }
    if (!b.Running() && b.RxUsed() == 0) {
      link.Wait(100, false);
      anchor = Clock::now(), paced = 0;
      continue;
    }
    if (speed > 0) {
      const double due = std::chrono::duration<double>(Clock::now() - anchor).count() * speed;
      if ((paced + 1) * tick_s > due) {
        const double wait_s = ((paced + 1) * tick_s - due) / speed;
        link.Wait(static_cast<int>(wait_s * 1e3), false);  // wakes early for host input
        continue;
      }
      ++paced;
    }
    b.Tick();
  }
  std::fprintf(stderr, "smatwin serve: exit at tick %u, state %d, fault %s\n", b.now(),
               static_cast<int>(sma_fw_state(&b.fw())), sma_fault_name(b.fw().fault.reason));
  return 0;
}

}  // namespace smatwin
