// Test helper: the host side of the link on a TwinBoard's rings (frames, calls, uploads).
#pragma once

#include <algorithm>
#include <cassert>
#include <cstdint>
#include <cstring>
#include <vector>

#include "edges.hpp"
#include "twin_board.hpp"

extern "C" {
#include "sma/proto.h"
}

namespace smatwin {
namespace testing {

struct Frame {
  uint8_t type, seq;
  std::vector<uint8_t> payload;
};

// The host side of the link, on the board's rings.
struct Host {
  TwinBoard& b;
  uint8_t seq = 40;
  std::vector<uint8_t> in;
  std::vector<Frame> other;  // telemetry and motion frames received meanwhile

  void Send(uint8_t type, const std::vector<uint8_t>& payload) {
    std::vector<uint8_t> f(SMA_FRAME_HDR + payload.size() + SMA_FRAME_CRC);
    f[0] = type;
    f[1] = seq;
    f[2] = 0;
    std::copy(payload.begin(), payload.end(), f.begin() + SMA_FRAME_HDR);
    std::vector<uint8_t> wire(SMA_COBS_MAX(f.size()) + 1);
    size_t n = sma_frame_build(f.data(), payload.size(), wire.data(), wire.size());
    b.Receive(wire.data(), n);
  }
  // Frames out of the board's TX so far.
  std::vector<Frame> Drain() {
    in.insert(in.end(), b.TxData(), b.TxData() + b.TxUsed());
    b.TxConsume(b.TxUsed());
    std::vector<Frame> out;
    for (;;) {
      auto z = std::find(in.begin(), in.end(), 0);
      if (z == in.end()) break;
      std::vector<uint8_t> chunk(in.begin(), z);
      in.erase(in.begin(), z + 1);
      int n = sma_cobs_decode(chunk.data(), chunk.size());
      assert(n >= 7);
      out.push_back(
          {chunk[0], chunk[1], std::vector<uint8_t>(chunk.begin() + 3, chunk.begin() + n - 4)});
    }
    return out;
  }
  // One command and its reply (the board's main loop runs; time only with `tick`).
  Frame Call(uint8_t type, const std::vector<uint8_t>& payload = {}) {
    Send(type, payload);
    for (int i = 0; i < 100; ++i) {
      b.Poll();
      for (Frame& f : Drain()) {
        if (f.type == (type | 0x80) && f.seq == seq) {
          ++seq;
          return f;
        }
        other.push_back(f);
      }
    }
    assert(false && "no reply");
    return {};
  }
};

inline std::vector<uint8_t> U32(uint32_t v) {
  return {static_cast<uint8_t>(v), static_cast<uint8_t>(v >> 8), static_cast<uint8_t>(v >> 16),
          static_cast<uint8_t>(v >> 24)};
}

inline void Upload(Host& h, const std::vector<uint8_t>& t) {
  uint32_t crc;
  std::memcpy(&crc, t.data() + t.size() - 4, 4);
  std::vector<uint8_t> p = U32(static_cast<uint32_t>(t.size()));
  std::vector<uint8_t> c = U32(crc);
  p.insert(p.end(), c.begin(), c.end());
  assert(h.Call(SMA_MSG_UPLOAD_BEGIN, p).payload[0] == 0);
  for (size_t off = 0; off < t.size(); off += 256) {
    std::vector<uint8_t> q = U32(static_cast<uint32_t>(off));
    q.insert(q.end(), t.begin() + off, t.begin() + std::min(t.size(), off + 256));
    assert(h.Call(SMA_MSG_UPLOAD_BLOCK, q).payload[0] == 0);
  }
  assert(h.Call(SMA_MSG_UPLOAD_END).payload[0] == 0);
}

// Board ticks with a main-loop pass each; every frame the board sends is kept in h.other.
inline void PumpFor(TwinBoard& b, Host& h, uint32_t ticks) {
  const uint32_t t0 = b.now();
  while (b.now() < t0 + ticks) {
    b.Tick();
    b.Poll();
    for (Frame& f : h.Drain()) h.other.push_back(f);
  }
}

// What a run sent: its edges and start tick (telemetry EDGE and RUN events) and its motion.
struct RunCapture {
  std::vector<Edge> edges;
  std::vector<MotionSample> motion;
  uint32_t start = 0;
};
inline RunCapture Capture(const std::vector<Frame>& frames) {
  RunCapture c;
  for (const Frame& f : frames) {
    if (f.type == SMA_MSG_TELEMETRY) {
      for (int i = 0; i < f.payload[2]; ++i) {
        const uint8_t* e = &f.payload[3 + 8 * i];
        uint32_t tick = e[0] | e[1] << 8 | e[2] << 16 | static_cast<uint32_t>(e[3]) << 24;
        if (e[4] == 1) c.edges.push_back({tick, e[5], e[6]});
        if (e[4] == 5 && e[6] == 1) c.start = tick;
      }
    } else if (f.type == kMotionFrame) {
      MotionSample m;
      assert(DecodeMotion(f.payload.data(), f.payload.size(), &m));
      c.motion.push_back(m);
    }
  }
  return c;
}

}  // namespace testing
}  // namespace smatwin
