// Sparse LDL^T (scalar or on B x B blocks): symbolic analysis once, allocation-free
// refactorisation.
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>
#include <vector>

namespace smatwin {

// Compressed sparse column matrix holding both triangles of a symmetric matrix.
struct Csc {
  int n = 0;
  std::vector<int> p, i;
  std::vector<double> x;
};

// Up-looking block LDL^T, L unit block lower triangular and D block diagonal (dense B x B
// pivots, not pivoted inside), on a fill-reducing order of the block graph (AMD, Eigen), with the
// symbolic analysis done once and an allocation-free numeric refactorisation. Why blocks: the
// particle models' Jacobians couple whole 3x3 (2x2) blocks, so the scalar algorithm spends its
// time on index chasing; here each update is one small dense product of the same flops.
// Any a.n that is a multiple of B; a block with any stored entry is treated as wholly stored
// (its other entries zero). B = 1 is the scalar algorithm (Ldl), the same arithmetic as before
// the blocks, so the planar twin's results are unchanged to the bit.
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
  // Scalar entries stored in L below the diagonal blocks (B*B per block).
  int nnz_l() const { return static_cast<int>(li_.size()) * B * B; }

 private:
  template <class T>
  using AVec = std::vector<T, Eigen::aligned_allocator<T>>;
  int nb_ = 0;
  std::vector<int> ap_, ai_;  // block pattern of A (both triangles), block columns
  std::vector<int> aoff_;     // per scalar entry of the analysed Csc: its place in ax_
  std::vector<int> perm_, pinv_, lp_, parent_, lnz_, li_, flag_, pattern_;
  // L by rows for the forward solve, which then gathers into a register instead of scattering
  // into memory: row k's blocks are lx_[rpos_[t]] in columns rcol_[t], t in [rp_[k], rp_[k+1]),
  // columns ascending (the column sweep's order of updates, so the rounding is the same).
  std::vector<int> rp_, rcol_, rpos_;
  AVec<Blk> ax_, lx_, dinv_, y_;  // dinv_: D_k^-1 (B = 1: d_k itself, divided by)
  mutable AVec<BVec> work_;
};

extern template class BlockLdl<1>;
extern template class BlockLdl<2>;
extern template class BlockLdl<3>;

// The scalar factor (the planar twin, whose Jacobian couples 2x2 blocks, keeps it: its steel
// ring's crawl is so sensitive that the block version's rounding alone moved it).
using Ldl = BlockLdl<1>;

}  // namespace smatwin
