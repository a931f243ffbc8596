// Entry points of `smatwin serve` (the twin as a virtual board) and `smatwin replay`.
#pragma once

#include <string>
#include <vector>

namespace smatwin {

// argv after the subcommand; return the process exit status. Usage and flags:
// docs/twin-serve.md.
int ServeMain(const std::vector<std::string>& args);
int ReplayMain(const std::vector<std::string>& args);

extern const char* kServeUsage;
extern const char* kReplayUsage;

}  // namespace smatwin
