// The twin as a virtual board: the firmware core on a hal whose coil outputs drive the twin.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "scene.hpp"
#include "sim.hpp"
#include "sphere/sphere_sim.hpp"

extern "C" {
#include "sma/firmware.h"
}

namespace smatwin {

// Frame type of the twin-only motion telemetry (docs/spec/protocol.md section 7.1).
constexpr uint8_t kMotionFrame = 0x71;

// One sample of the predicted motion, in the board's time.
struct MotionSample {
  uint32_t tick = 0;
  double com_x = 0, com_y = 0;  // m, world frame (x along the ground, y up)
  double angle = 0;             // rad, ring rotation since the start, counter-clockwise, unwrapped
  int contacts = 0;             // shell particles touching the ground
  std::vector<double> force;    // N, active force of the coil on each board channel (0: none)
};

// Payload of a motion frame (protocol.md 7.1) and its inverse (tests, replay).
std::vector<uint8_t> EncodeMotion(const MotionSample& m);
bool DecodeMotion(const uint8_t* p, size_t len, MotionSample* out);

struct TwinBoardOptions {
  int channels = 9;             // 9 or 22: "smatwin-9" / "smatwin-22"
  std::string flash;            // file holding both slots (kept across runs); empty: in memory
  uint32_t motion_ticks = 100;  // motion telemetry every this many ticks (0: never)
  std::string trace;            // PWM edge trace "tick channel level" (like sma_posix --trace)
};

// One process has one virtual board: the hal is a set of C functions, routed to the instance
// that is alive (constructing a second one while the first lives throws).
class TwinBoard {
 public:
  // With `sphere` set the robot is the spherical one of that scene (22 channels, coils wired
  // by the table's channel names A100..B0-1-1; `scene` is then unused).
  TwinBoard(const SceneDef& scene, const TwinBoardOptions& opt,
            const sphere::SphereScene* sphere = nullptr);
  ~TwinBoard();
  TwinBoard(const TwinBoard&) = delete;
  TwinBoard& operator=(const TwinBoard&) = delete;

  // The link side of the UART: bytes from the host (a full ring drops and counts them), and
  // the bytes the board has queued for the host.
  void Receive(const uint8_t* data, size_t len);
  const uint8_t* TxData() const { return tx_.data() + tx_off_; }
  size_t TxUsed() const { return tx_.size() - tx_off_; }
  void TxConsume(size_t n);
  size_t RxUsed() const { return rx_.size() - rx_off_; }

  // One main-loop pass (sma_fw_poll, then motion frames between whole firmware frames).
  void Poll();
  // One board tick: sma_fw_tick, the PWM falls due, then the robot up to this tick.
  void Tick();
  // Output the host has not taken: a virtual-time loop holds time while this is true.
  bool OutputPending() const;
  bool Running() const { return fw_.running; }
  uint32_t now() const { return tick_; }
  const sma_fw& fw() const { return fw_; }
  const sma_board& board() const { return board_; }
  // The robot at the current tick (builds it if the board has not driven it yet).
  MotionSample Sample();
  const Simulator* robot() const { return sim_.get(); }
  const sphere::SphereSimulator* sphere_robot() const { return sphere_.get(); }

  // hal, called through the C functions in twin_hal.cpp
  void PwmPeriod(const uint16_t* hi, uint8_t n, uint16_t period);
  void PwmAllOff();
  uint32_t PwmLevels() const { return levels_; }
  size_t UartRead(uint8_t* buf, size_t cap);
  size_t UartWrite(const uint8_t* data, size_t len);
  size_t UartTxFree() const;
  uint32_t RxDropped() const { return rx_dropped_; }
  const uint8_t* FlashSlot(uint8_t slot) const;
  bool FlashErase(uint8_t slot);
  bool FlashWrite(uint8_t slot, uint32_t offset, const void* data, uint32_t len);

  static TwinBoard* current();

 private:
  void SetLevel(int c, bool high);
  void AfterTick();
  void BuildRobot(const std::vector<bool>& driven);
  void AdvanceRobotTo(uint32_t tick);
  std::vector<bool> DrivenBy(int pattern) const;

  SceneDef scene_;
  TwinBoardOptions opt_;
  sma_board board_{};
  std::vector<std::string> labels_;  // robot coil label of each channel (wiring)
  sma_fw fw_{};
  uint32_t tick_ = 0;

  // PWM
  std::array<uint16_t, SMA_MAX_CHANNELS> hi_{};
  uint16_t period_ = 0;
  uint32_t period_start_ = 0;
  bool pwm_active_ = false;
  uint32_t levels_ = 0;
  FILE* trace_ = nullptr;

  // UART
  std::vector<uint8_t> rx_, tx_;
  size_t rx_off_ = 0, tx_off_ = 0;
  uint32_t rx_dropped_ = 0;
  std::vector<std::vector<uint8_t>> motion_q_;  // whole wire frames waiting for a gap

  // flash
  uint8_t* flash_ = nullptr;
  std::vector<uint8_t> flash_mem_;
  size_t flash_map_len_ = 0;

  // robot
  std::unique_ptr<Simulator> sim_;
  bool wiring_fixed_ = false;  // a pattern has driven the robot: its coils are what they are
  bool was_running_ = false;
  bool chord_ = false;
  uint32_t robot_tick_ = 0;    // the robot has been integrated up to this tick
  uint32_t drive_levels_ = 0;  // channel levels since robot_tick_
  double angle_ = 0;           // unwrapped ring rotation at the last sample
  // The spherical robot instead (motion frames: com_x = world x, com_y = height z, angle =
  // rotation about world -y, the ring's counter-clockwise in the x-z plane, unwrapped).
  std::unique_ptr<sphere::SphereScene> sphere_scene_;
  std::unique_ptr<sphere::SphereSimulator> sphere_;
  Eigen::Quaterniond sphere_q_ = Eigen::Quaterniond::Identity();  // at the last sample
  uint32_t motion_origin_ = 0;
};

}  // namespace smatwin
