// The twin as a virtual board: firmware context, UART rings, flash, PWM, and the robot it drives.
#include "twin_board.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

extern "C" {
#include "hal_flash.h"
#include "hal_pwm.h"
#include "hal_system.h"
#include "sma/proto.h"
}

namespace smatwin {
namespace {

constexpr uint32_t kSlotSize = 16384;  // as on posix and the M4 ports: table max 13292
constexpr size_t kRxCap = 4096;        // window 4, as posix
constexpr size_t kTxCap = 65536;
TwinBoard* g_current = nullptr;

void Put32(std::vector<uint8_t>& b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
uint32_t Get32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}
int32_t Round32(double x) {
  if (!std::isfinite(x)) return 0;
  double r = std::round(x);
  if (r > 2147483647.0) return 2147483647;
  if (r < -2147483648.0) return -2147483647 - 1;
  return static_cast<int32_t>(r);
}

}  // namespace

std::vector<uint8_t> EncodeMotion(const MotionSample& m) {
  std::vector<uint8_t> p;
  Put32(p, m.tick);
  p.push_back(static_cast<uint8_t>(m.force.size()));
  p.push_back(static_cast<uint8_t>(std::min(m.contacts, 255)));
  Put32(p, static_cast<uint32_t>(Round32(m.com_x * 1e6)));  // um
  Put32(p, static_cast<uint32_t>(Round32(m.com_y * 1e6)));
  Put32(p, static_cast<uint32_t>(Round32(m.angle * 1e6)));                     // urad
  for (double f : m.force) Put32(p, static_cast<uint32_t>(Round32(f * 1e6)));  // uN
  return p;
}

bool DecodeMotion(const uint8_t* p, size_t len, MotionSample* out) {
  if (len < 18) return false;
  const int n = p[4];
  if (len != 18u + 4u * n) return false;
  out->tick = Get32(p);
  out->contacts = p[5];
  out->com_x = static_cast<int32_t>(Get32(p + 6)) * 1e-6;
  out->com_y = static_cast<int32_t>(Get32(p + 10)) * 1e-6;
  out->angle = static_cast<int32_t>(Get32(p + 14)) * 1e-6;
  out->force.resize(n);
  for (int c = 0; c < n; ++c) out->force[c] = static_cast<int32_t>(Get32(p + 18 + 4 * c)) * 1e-6;
  return true;
}

TwinBoard* TwinBoard::current() { return g_current; }

TwinBoard::TwinBoard(const SceneDef& scene, const TwinBoardOptions& opt,
                     const sphere::SphereScene* sphere)
    : scene_(scene), opt_(opt) {
  if (sphere != nullptr) {
    if (opt.channels != 22)
      throw std::runtime_error("--channels: the spherical robot has 22 coils: a 22-channel board");
    sphere_scene_ = std::make_unique<sphere::SphereScene>(*sphere);
  }
  if (g_current != nullptr) throw std::runtime_error("one virtual board per process");
  // Reset: outputs off before anything else (hal_system.h boot order).
  levels_ = 0;
  const sma_board* base = sma_board_by_channels(static_cast<uint8_t>(opt.channels));
  if (base == nullptr || (opt.channels != 9 && opt.channels != 22))
    throw std::runtime_error("--channels: the twin is a 9- or 22-channel board, not " +
                             std::to_string(opt.channels));
  board_ = *base;
  std::snprintf(board_.name, sizeof board_.name, "smatwin-%d", opt.channels);
  // The robot's coils A..I: on the 9-channel board the channels of the same name; on the
  // 22-channel board channels 0..8 (the rest drive nothing).
  for (int c = 0; c < opt.channels; ++c)
    labels_.push_back(c < 9 ? std::string(1, static_cast<char>('A' + c)) : board_.channel_name[c]);
  if (sphere_scene_) labels_ = sphere::SphereChannelNames();  // the sphere's table order

  if (opt.flash.empty()) {
    flash_mem_.assign(2 * kSlotSize, 0xFF);
    flash_ = flash_mem_.data();
  } else {
    const size_t size = 2 * kSlotSize;
    int fd = open(opt.flash.c_str(), O_RDWR | O_CREAT, 0644);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0)
      throw std::runtime_error("--flash " + opt.flash + ": " + std::strerror(errno));
    if (static_cast<size_t>(st.st_size) < size) {  // a new chip: erased
      std::vector<uint8_t> ff(size - st.st_size, 0xFF);
      if (pwrite(fd, ff.data(), ff.size(), st.st_size) != static_cast<ssize_t>(ff.size())) {
        close(fd);
        throw std::runtime_error("--flash " + opt.flash + ": cannot extend the file");
      }
    }
    void* p = mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    close(fd);
    if (p == MAP_FAILED) throw std::runtime_error("--flash " + opt.flash + ": cannot map it");
    flash_ = static_cast<uint8_t*>(p);
    flash_map_len_ = size;
  }
  if (!opt.trace.empty()) {
    trace_ = std::fopen(opt.trace.c_str(), "w");
    if (trace_ == nullptr)
      throw std::runtime_error("--trace " + opt.trace + ": " + std::strerror(errno));
  }
  g_current = this;
  hal_pwm_init(board_.channel_count);
  hal_wdt_start(SMA_WDT_TIMEOUT_MS);
  sma_fw_init(&fw_, &board_, static_cast<uint8_t>(hal_reset_reason()));
  // The robot rests on the ground from the start (settled), wired as the scene says; coil I
  // (scene chord "auto") is decided by the first pattern that runs.
  BuildRobot(std::vector<bool>(board_.channel_count, false));
}

TwinBoard::~TwinBoard() {
  PwmAllOff();
  if (trace_ != nullptr) std::fclose(trace_);
  if (flash_map_len_ != 0) munmap(flash_, flash_map_len_);
  g_current = nullptr;
}

std::vector<bool> TwinBoard::DrivenBy(int pattern) const {
  std::vector<bool> d(board_.channel_count, false);
  if (!fw_.have_table || pattern >= fw_.table.pattern_count) return d;
  const sma_pattern& pat = fw_.table.patterns[pattern];
  for (int s = 0; s < pat.step_count; ++s)
    for (int c = 0; c < board_.channel_count; ++c)
      if (sma_step_duty(&fw_.table, static_cast<uint16_t>(pat.first_step + s),
                        static_cast<uint8_t>(c)))
        d[c] = true;
  return d;
}

void TwinBoard::BuildRobot(const std::vector<bool>& driven) {
  if (sphere_scene_) {
    sphere_ = std::make_unique<sphere::SphereSimulator>(*sphere_scene_, labels_, driven);
    sphere_->Begin(false);
    sphere_q_ = sphere_->CurrentPose().q;
    chord_ = false;
    robot_tick_ = tick_;
    drive_levels_ = levels_;
    angle_ = 0;
    motion_origin_ = tick_;
    return;
  }
  sim_ = std::make_unique<Simulator>(scene_, labels_, driven);
  sim_->Begin(false);
  chord_ = sim_->model().has_chord;
  robot_tick_ = tick_;
  drive_levels_ = levels_;
  angle_ = 0;
  motion_origin_ = tick_;
}

void TwinBoard::AdvanceRobotTo(uint32_t tick) {
  if (tick == robot_tick_) return;
  std::array<double, SMA_MAX_CHANNELS> on{};
  for (int c = 0; c < board_.channel_count; ++c) on[c] = (drive_levels_ >> c) & 1u ? 1.0 : 0.0;
  const double tick_s = board_.tick_us * 1e-6;
  if (sphere_)
    sphere_->Advance((tick - robot_tick_) * tick_s, on, false);
  else
    sim_->Advance((tick - robot_tick_) * tick_s, on, false);
  robot_tick_ = tick;
}

MotionSample TwinBoard::Sample() {
  AdvanceRobotTo(tick_);
  if (sphere_) {
    MotionSample out;
    out.tick = tick_;
    const Eigen::Vector3d com = sphere_->CenterOfMass();
    out.com_x = com.x();
    out.com_y = com.z();
    // Rotation since the last sample about world -y, accumulated (unwrapped).
    const sphere::Pose pose = sphere_->CurrentPose();
    const Eigen::AngleAxisd d(pose.q * sphere_q_.inverse());
    angle_ += d.angle() * d.axis().dot(Eigen::Vector3d(0, -1, 0));
    sphere_q_ = pose.q;
    out.angle = angle_;
    for (const sphere::Anchor3& an : sphere_->state().anchors) out.contacts += an.touching ? 1 : 0;
    out.force.assign(board_.channel_count, 0.0);
    const sphere::SphereModel& sm = sphere_->model();
    for (size_t k = 0; k < sm.coils.size(); ++k)
      if (sm.coils[k].channel >= 0) out.force[sm.coils[k].channel] = sphere_->state().force[k];
    return out;
  }
  const Model& m = sim_->model();
  const State& s = sim_->state();
  MotionSample out;
  out.tick = tick_;
  Vec2 com = sim_->CenterOfMass();
  out.com_x = com.x();
  out.com_y = com.y();
  // Ring rotation: the best-fit rotation of the shell about its centre since the model's
  // initial placement (2-D Procrustes), unwrapped against the previous sample.
  Vec2 c0(0, 0), c1(0, 0);
  for (int p = 0; p < m.n_shell; ++p) {
    c0 += P(m.q0, p);
    c1 += P(s.q, p);
  }
  c0 /= m.n_shell;
  c1 /= m.n_shell;
  double sx = 0, sy = 0;
  for (int p = 0; p < m.n_shell; ++p) {
    Vec2 a = P(m.q0, p) - c0, b = P(s.q, p) - c1;
    sx += a.dot(b);
    sy += a.x() * b.y() - a.y() * b.x();
  }
  double th = std::atan2(sy, sx);
  double d = std::remainder(th - angle_, 2 * M_PI);
  angle_ += d;
  out.angle = angle_;
  for (const Anchor& an : s.anchors) out.contacts += an.touching ? 1 : 0;
  out.force.assign(board_.channel_count, 0.0);
  for (size_t k = 0; k < m.coils.size(); ++k)
    if (m.coils[k].channel >= 0) out.force[m.coils[k].channel] = s.force[k];
  return out;
}

void TwinBoard::Receive(const uint8_t* data, size_t len) {
  for (size_t i = 0; i < len; ++i) {
    if (RxUsed() < kRxCap)
      rx_.push_back(data[i]);
    else
      ++rx_dropped_;  // like a UART: a full ring drops what arrives
  }
}

void TwinBoard::TxConsume(size_t n) {
  tx_off_ += std::min(n, TxUsed());
  if (tx_off_ == tx_.size()) {
    tx_.clear();
    tx_off_ = 0;
  } else if (tx_off_ > kTxCap) {
    tx_.erase(tx_.begin(), tx_.begin() + static_cast<long>(tx_off_));
    tx_off_ = 0;
  }
}

size_t TwinBoard::UartRead(uint8_t* buf, size_t cap) {
  size_t n = std::min(cap, RxUsed());
  std::memcpy(buf, rx_.data() + rx_off_, n);
  rx_off_ += n;
  if (rx_off_ == rx_.size()) {
    rx_.clear();
    rx_off_ = 0;
  }
  return n;
}

size_t TwinBoard::UartWrite(const uint8_t* data, size_t len) {
  size_t n = std::min(len, UartTxFree());
  tx_.insert(tx_.end(), data, data + n);
  return n;
}

size_t TwinBoard::UartTxFree() const { return kTxCap - std::min(kTxCap, TxUsed()); }

void TwinBoard::Poll() {
  sma_fw_poll(&fw_);
  // Motion frames go between whole firmware frames, never into one.
  while (!motion_q_.empty() && fw_.tx_len == 0 && UartTxFree() >= motion_q_.front().size()) {
    UartWrite(motion_q_.front().data(), motion_q_.front().size());
    motion_q_.erase(motion_q_.begin());
  }
}

bool TwinBoard::OutputPending() const { return sma_fw_output_pending(&fw_) || !motion_q_.empty(); }

void TwinBoard::Tick() {
  if (fw_.running && !was_running_) {
    // A run begins. At the first one coil I exists if the scene says so, or ("auto") if this
    // pattern drives it; the robot has not moved yet, so rebuilding it changes nothing else.
    // Later runs find the robot as it is.
    const std::vector<bool> d = DrivenBy(fw_.run_pattern);
    const std::string& chord = scene_.coils.chord;
    const bool want =
        !sphere_ && (chord == "on" || (chord == "auto" && d.size() > 8 && d[8]));  // ring only
    if (!wiring_fixed_ && want != chord_) BuildRobot(d);
    if (wiring_fixed_ && want && !chord_)
      std::fprintf(stderr,
                   "smatwin serve: pattern %u drives channel 8 (I), but this robot was built "
                   "without coil I at the first run: restart the twin to have it\n",
                   static_cast<unsigned>(fw_.run_pattern));
    wiring_fixed_ = true;
  }
  was_running_ = fw_.running;
  ++tick_;
  sma_fw_tick(&fw_, tick_);
  AfterTick();
  if (levels_ != drive_levels_) {
    // The drive changed at this tick: the robot catches up to it with the old levels.
    AdvanceRobotTo(tick_);
    drive_levels_ = levels_;
  }
  if (opt_.motion_ticks != 0 && (tick_ - motion_origin_) % opt_.motion_ticks == 0 &&
      (fw_.tlm.enabled & (SMA_TLM_EDGES | SMA_TLM_EVENTS)) != 0) {
    std::vector<uint8_t> payload = EncodeMotion(Sample());
    std::vector<uint8_t> frame(SMA_FRAME_HDR + payload.size() + SMA_FRAME_CRC);
    frame[0] = kMotionFrame;
    frame[1] = 0;
    frame[2] = fw_.window;
    std::copy(payload.begin(), payload.end(), frame.begin() + SMA_FRAME_HDR);
    std::vector<uint8_t> wire(SMA_COBS_MAX(frame.size()) + 1);
    size_t n = sma_frame_build(frame.data(), payload.size(), wire.data(), wire.size());
    wire.resize(n);
    motion_q_.push_back(std::move(wire));
  }
}

// ---- PWM, as sma_posix emulates it (hal_pwm.h) ----

void TwinBoard::SetLevel(int c, bool high) {
  const uint32_t bit = 1u << c;
  if (((levels_ & bit) != 0) == high) return;
  levels_ = high ? (levels_ | bit) : (levels_ & ~bit);
  if (trace_ != nullptr) std::fprintf(trace_, "%u %d %d\n", tick_, c, high ? 1 : 0);
}

void TwinBoard::PwmPeriod(const uint16_t* hi, uint8_t n, uint16_t period) {
  period_ = period;
  period_start_ = tick_;
  pwm_active_ = true;
  for (int c = 0; c < n && c < static_cast<int>(SMA_MAX_CHANNELS); ++c) {
    hi_[c] = hi[c];
    SetLevel(c, hi[c] > 0);
  }
}

void TwinBoard::PwmAllOff() {
  for (int c = 0; c < static_cast<int>(SMA_MAX_CHANNELS); ++c) {
    if (levels_ & (1u << c)) SetLevel(c, false);
    hi_[c] = 0;
  }
  levels_ = 0;
  pwm_active_ = false;
}

void TwinBoard::AfterTick() {
  if (!pwm_active_) return;
  const uint32_t el = tick_ - period_start_;
  if (el >= period_) {  // nobody renewed the period: everything goes low (hal_pwm.h)
    PwmAllOff();
    return;
  }
  for (int c = 0; c < board_.channel_count; ++c)
    if ((levels_ & (1u << c)) && hi_[c] < period_ && el >= hi_[c]) SetLevel(c, false);
}

// ---- flash: NOR semantics (erase to 0xFF, programming clears bits) ----

const uint8_t* TwinBoard::FlashSlot(uint8_t slot) const {
  return flash_ + static_cast<size_t>(slot) * kSlotSize;
}

bool TwinBoard::FlashErase(uint8_t slot) {
  if (slot >= HAL_FLASH_SLOTS) return false;
  std::memset(flash_ + static_cast<size_t>(slot) * kSlotSize, 0xFF, kSlotSize);
  return true;
}

bool TwinBoard::FlashWrite(uint8_t slot, uint32_t offset, const void* data, uint32_t len) {
  if (slot >= HAL_FLASH_SLOTS || (offset & 3u) || (len & 3u) || offset + len > kSlotSize)
    return false;
  uint8_t* p = flash_ + static_cast<size_t>(slot) * kSlotSize + offset;
  const uint8_t* d = static_cast<const uint8_t*>(data);
  for (uint32_t i = 0; i < len; ++i) p[i] &= d[i];
  return std::memcmp(p, d, len) == 0;
}

}  // namespace smatwin
