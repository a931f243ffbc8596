// Sparse LDL^T: (block) pattern and AMD order once, then an up-looking numeric factorisation.
#include "ldl.hpp"

#include <Eigen/LU>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>
#include <algorithm>
#include <stdexcept>
#include <string>

namespace smatwin {

template <int B>
void BlockLdl<B>::Analyze(const Csc& a) {
  static_assert(sizeof(Blk) == sizeof(double) * B * B, "blocks must be packed");
  if (a.n % B != 0)
    throw std::invalid_argument("BlockLdl: matrix size " + std::to_string(a.n) +
                                " is not a multiple of the block size " + std::to_string(B));
  const int nb = a.n / B;
  nb_ = nb;
  // Block pattern: the block rows met in each block column, once each (marker per column).
  ap_.assign(nb + 1, 0);
  ai_.clear();
  std::vector<int> mark(nb, -1), slot_of(nb, -1);
  aoff_.assign(a.i.size(), 0);
  for (int J = 0; J < nb; ++J) {
    ap_[J] = static_cast<int>(ai_.size());
    for (int c = B * J; c < B * J + B; ++c)
      for (int k = a.p[c]; k < a.p[c + 1]; ++k) {
        const int I = a.i[k] / B;
        if (mark[I] != J) {
          mark[I] = J;
          slot_of[I] = static_cast<int>(ai_.size());
          ai_.push_back(I);
        }
        aoff_[k] = slot_of[I] * B * B + (a.i[k] % B) + (c % B) * B;
      }
  }
  ap_[nb] = static_cast<int>(ai_.size());
  ax_.assign(ai_.size(), Blk::Zero());

  Eigen::SparseMatrix<double, Eigen::ColMajor, int> m(nb, nb);
  std::vector<Eigen::Triplet<double, int>> trip;
  for (int c = 0; c < nb; ++c)
    for (int k = ap_[c]; k < ap_[c + 1]; ++k) trip.emplace_back(ai_[k], c, 1.0);
  m.setFromTriplets(trip.begin(), trip.end());
  Eigen::AMDOrdering<int> amd;
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
  amd(m, perm);
  perm_.assign(perm.indices().data(), perm.indices().data() + nb);
  pinv_.assign(nb, 0);
  for (int k = 0; k < nb; ++k) pinv_[perm_[k]] = k;

  // Elimination tree and block column counts of L (Davis' LDL symbolic step on blocks). The
  // walk for row k meets exactly the columns of L's row k: they are kept too, for the solve.
  lp_.assign(nb + 1, 0);
  parent_.assign(nb, -1);
  lnz_.assign(nb, 0);
  flag_.assign(nb, 0);
  rp_.assign(nb + 1, 0);
  rcol_.clear();
  for (int k = 0; k < nb; ++k) {
    flag_[k] = k;
    const int kk = perm_[k];
    for (int p = ap_[kk]; p < ap_[kk + 1]; ++p) {
      int i = pinv_[ai_[p]];
      if (i < k) {
        for (; flag_[i] != k; i = parent_[i]) {
          if (parent_[i] == -1) parent_[i] = k;
          lnz_[i]++;
          flag_[i] = k;
          rcol_.push_back(i);
        }
      }
    }
    rp_[k + 1] = static_cast<int>(rcol_.size());
    // Columns ascending, the column sweep's order (the walk meets them in another).
    std::sort(rcol_.begin() + rp_[k], rcol_.end());
  }
  for (int k = 0; k < nb; ++k) lp_[k + 1] = lp_[k] + lnz_[k];
  // Where Factor puts each row's blocks: row k's block in column i comes after those of the
  // rows before k in that column.
  rpos_.assign(rcol_.size(), 0);
  std::fill(lnz_.begin(), lnz_.end(), 0);
  for (size_t t = 0; t < rcol_.size(); ++t) rpos_[t] = lp_[rcol_[t]] + lnz_[rcol_[t]]++;
  li_.assign(lp_[nb], 0);
  lx_.assign(lp_[nb], Blk::Zero());
  dinv_.assign(nb, Blk::Zero());
  y_.assign(nb, Blk::Zero());
  pattern_.assign(nb, 0);
  work_.assign(nb, BVec::Zero());
}

template <int B>
bool BlockLdl<B>::Factor(const Csc& a) {
  const int nb = nb_;
  double* axs = ax_[0].data();
  for (Blk& b : ax_) b.setZero();
  for (size_t k = 0; k < a.x.size(); ++k) axs[aoff_[k]] += a.x[k];
  const int *ap = ap_.data(), *ai = ai_.data(), *perm = perm_.data(), *pinv = pinv_.data();
  const int *lp = lp_.data(), *parent = parent_.data();
  int *flag = flag_.data(), *lnz = lnz_.data(), *pattern = pattern_.data(), *li = li_.data();
  Blk *y = y_.data(), *lx = lx_.data(), *dinv = dinv_.data();
  const Blk* ax = ax_.data();
  for (int k = 0; k < nb; ++k) {
    // Block row k of L: a sparse triangular solve on the reach of A's column k in the etree.
    y[k].setZero();
    int top = nb;
    flag[k] = k;
    lnz[k] = 0;
    const int kk = perm[k];
    for (int p = ap[kk]; p < ap[kk + 1]; ++p) {
      int i = pinv[ai[p]];
      if (i <= k) {
        y[i] += ax[p];
        int len = 0;
        for (; flag[i] != k; i = parent[i]) {
          pattern[len++] = i;
          flag[i] = k;
        }
        while (len > 0) pattern[--top] = pattern[--len];
      }
    }
    Blk dk = y[k];
    y[k].setZero();
    for (; top < nb; ++top) {
      const int i = pattern[top];
      const Blk yi = y[i];  // D_i L_ki^T
      y[i].setZero();
      const int p2 = lp[i] + lnz[i];
      for (int p = lp[i]; p < p2; ++p) y[li[p]].noalias() -= lx[p] * yi;
      Blk l_ki;
      if constexpr (B == 1)
        l_ki(0, 0) = yi(0, 0) / dinv[i](0, 0);
      else
        l_ki = yi.transpose() * dinv[i];
      dk.noalias() -= l_ki * yi;
      li[p2] = k;
      lx[p2] = l_ki;
      lnz[i]++;
    }
    if constexpr (B == 1) {
      dinv[k] = dk;
      if (dk(0, 0) == 0.0 || !(dk(0, 0) == dk(0, 0))) return false;
    } else {
      bool invertible = false;
      double det = 0;
      dk.computeInverseAndDetWithCheck(dinv[k], det, invertible, 0.0);
      if (!invertible || !dinv[k].allFinite()) return false;
    }
  }
  return true;
}

template <int B>
void BlockLdl<B>::Solve(double* x) const {
  const int nb = nb_;
  const int *lp = lp_.data(), *li = li_.data(), *perm = perm_.data();
  const Blk *lx = lx_.data(), *dinv = dinv_.data();
  BVec* w = work_.data();
  const int *rp = rp_.data(), *rcol = rcol_.data(), *rpos = rpos_.data();
  for (int k = 0; k < nb; ++k) {
    BVec wk = Eigen::Map<const BVec>(x + B * perm[k]);
    for (int t = rp[k]; t < rp[k + 1]; ++t) wk.noalias() -= lx[rpos[t]] * w[rcol[t]];
    w[k] = wk;
  }
  for (int j = 0; j < nb; ++j) {
    if constexpr (B == 1)
      w[j](0) /= dinv[j](0, 0);
    else
      w[j] = dinv[j] * w[j];
  }
  for (int j = nb - 1; j >= 0; --j) {
    BVec wj = w[j];
    for (int p = lp[j]; p < lp[j + 1]; ++p) wj.noalias() -= lx[p].transpose() * w[li[p]];
    w[j] = wj;
  }
  for (int k = 0; k < nb; ++k) Eigen::Map<BVec>(x + B * perm[k]) = w[k];
}

template class BlockLdl<1>;
template class BlockLdl<2>;
template class BlockLdl<3>;

}  // namespace smatwin
