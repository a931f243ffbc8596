// Minimal NPY v1 writer (little-endian float64, C order) for trajectories.
#pragma once

#include <string>
#include <vector>

namespace smatwin {

// Writes data (rows x cols, row-major) as a .npy file numpy.load reads; throws on I/O error.
void WriteNpy(const std::string& path, const std::vector<double>& data, int rows, int cols);

}  // namespace smatwin
