// The virtual board's serial line: a pseudo-terminal or one TCP client at a time.
#pragma once

#include <string>

#include "twin_board.hpp"

namespace smatwin {

class SerialLink {
 public:
  ~SerialLink();
  // Creates a pty whose slave is symlinked at `path` (open it with pyserial).
  void OpenPty(const std::string& path);
  // Listens on 127.0.0.1:port; one client at a time (pyserial socket://127.0.0.1:PORT).
  // Without a client, what the board sends is lost, as on a UART with nothing attached.
  void ListenTcp(int port);
  // Moves bytes between the line and the board's rings; true if anything moved.
  bool Pump(TwinBoard& b);
  // Waits up to timeout_ms for input (or, with want_write, room to write).
  void Wait(int timeout_ms, bool want_write);

 private:
  int fd_ = -1;      // pty master or the TCP client
  int listen_ = -1;  // TCP only
  int slave_ = -1;   // pty only: kept open so the master never sees a hangup
  bool tcp_ = false;
};

}  // namespace smatwin
