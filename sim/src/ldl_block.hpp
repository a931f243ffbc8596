// Sparse LDL^T on B x B blocks (a particle's coordinates): the same use as Ldl, 2-4x faster.
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>
#include <vector>

#include "ldl.hpp"

namespace smatwin {

// Up-looking block LDL^T, L unit block lower triangular and D block diagonal (dense B x B
// pivots, not pivoted inside), on a fill-reducing order of the block graph (AMD, Eigen), with the
// symbolic analysis done once and an allocation-free numeric refactorisation. Why blocks: the
// particle models' Jacobians couple whole 3x3 (2x2) blocks, so the scalar algorithm spends its
// time on index chasing; here each update is one small dense product of the same flops.
// Works on any matrix Ldl does when a.n is a multiple of B; a block with any stored entry is
// treated as wholly stored (its other entries zero).
template <int B>
class BlockLdl {
 public:
  using Blk = Eigen::Matrix<double, B, B>;
  using BVec = Eigen::Matrix<double, B, 1>;

  // Symbolic analysis for `a` (pattern only). Throws std::invalid_argument if a.n is not a
  // multiple of B.
  void Analyze(const Csc& a);
  // Numeric factorisation of `a` (same pattern as analysed); false if a pivot block is singular
  // or not finite.
  bool Factor(const Csc& a);
  // Solve in place: x <- A^-1 x.
  void Solve(double* x) const;
  // Scalar entries stored in L's off-diagonal blocks (B*B per block).
  int nnz_l() const { return static_cast<int>(li_.size()) * B * B; }

 private:
  template <class T>
  using AVec = std::vector<T, Eigen::aligned_allocator<T>>;
  int nb_ = 0;
  std::vector<int> ap_, ai_;  // block pattern of A (both triangles), block columns
  std::vector<int> aoff_;     // per scalar entry of the analysed Csc: its place in ax_
  std::vector<int> perm_, pinv_, lp_, parent_, lnz_, li_, flag_, pattern_;
  AVec<Blk> ax_, lx_, dinv_, y_;
  mutable AVec<BVec> work_;
};

extern template class BlockLdl<2>;
extern template class BlockLdl<3>;

}  // namespace smatwin
