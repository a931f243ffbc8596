// Sparse LDL^T with a symbolic analysis done once and allocation-free numeric refactorisation.
#pragma once

#include <vector>

namespace smatwin {

// Compressed sparse column matrix holding both triangles of a symmetric matrix.
struct Csc {
  int n = 0;
  std::vector<int> p, i;
  std::vector<double> x;
};

// Up-looking LDL^T (T. Davis' LDL algorithm) on a fixed pattern with a fill-reducing order.
class Ldl {
 public:
  // Symbolic analysis for `a` (pattern only); computes an AMD order (Eigen) once.
  void Analyze(const Csc& a);
  // Numeric factorisation of `a` (same pattern); false if a zero pivot is met.
  bool Factor(const Csc& a);
  // Solve in place: x <- A^-1 x.
  void Solve(double* x) const;
  int nnz_l() const { return static_cast<int>(li_.size()); }

 private:
  int n_ = 0;
  std::vector<int> perm_, pinv_, lp_, parent_, lnz_, li_, flag_, pattern_;
  std::vector<double> lx_, d_, y_;
  mutable std::vector<double> work_;
};

}  // namespace smatwin
