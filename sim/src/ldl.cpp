// Sparse LDL^T: AMD order from Eigen once, then Davis' LDL symbolic/numeric without allocation.
#include "ldl.hpp"

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>

namespace smatwin {

void Ldl::Analyze(const Csc& a) {
  n_ = a.n;
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> m(n_, n_);
  std::vector<Eigen::Triplet<double, int>> trip;
  for (int c = 0; c < n_; ++c)
    for (int k = a.p[c]; k < a.p[c + 1]; ++k) trip.emplace_back(a.i[k], c, 1.0);
  m.setFromTriplets(trip.begin(), trip.end());
  Eigen::AMDOrdering<int> amd;
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
  amd(m, perm);
  perm_.assign(perm.indices().data(), perm.indices().data() + n_);
  pinv_.assign(n_, 0);
  for (int k = 0; k < n_; ++k) pinv_[perm_[k]] = k;

  lp_.assign(n_ + 1, 0);
  parent_.assign(n_, -1);
  lnz_.assign(n_, 0);
  flag_.assign(n_, 0);
  for (int k = 0; k < n_; ++k) {
    parent_[k] = -1;
    flag_[k] = k;
    lnz_[k] = 0;
    int kk = perm_[k];
    for (int p = a.p[kk]; p < a.p[kk + 1]; ++p) {
      int i = pinv_[a.i[p]];
      if (i < k) {
        for (; flag_[i] != k; i = parent_[i]) {
          if (parent_[i] == -1) parent_[i] = k;
          lnz_[i]++;
          flag_[i] = k;
        }
      }
    }
  }
  for (int k = 0; k < n_; ++k) lp_[k + 1] = lp_[k] + lnz_[k];
  li_.assign(lp_[n_], 0);
  lx_.assign(lp_[n_], 0.0);
  d_.assign(n_, 0.0);
  y_.assign(n_, 0.0);
  pattern_.assign(n_, 0);
  work_.assign(n_, 0.0);
}

bool Ldl::Factor(const Csc& a) {
  for (int k = 0; k < n_; ++k) {
    y_[k] = 0.0;
    int top = n_;
    flag_[k] = k;
    lnz_[k] = 0;
    int kk = perm_[k];
    for (int p = a.p[kk]; p < a.p[kk + 1]; ++p) {
      int i = pinv_[a.i[p]];
      if (i <= k) {
        y_[i] += a.x[p];
        int len = 0;
        for (; flag_[i] != k; i = parent_[i]) {
          pattern_[len++] = i;
          flag_[i] = k;
        }
        while (len > 0) pattern_[--top] = pattern_[--len];
      }
    }
    d_[k] = y_[k];
    y_[k] = 0.0;
    for (; top < n_; ++top) {
      int i = pattern_[top];
      double yi = y_[i];
      y_[i] = 0.0;
      int p2 = lp_[i] + lnz_[i];
      for (int p = lp_[i]; p < p2; ++p) y_[li_[p]] -= lx_[p] * yi;
      double l_ki = yi / d_[i];
      d_[k] -= l_ki * yi;
      li_[p2] = k;
      lx_[p2] = l_ki;
      lnz_[i]++;
    }
    if (d_[k] == 0.0 || !(d_[k] == d_[k])) return false;
  }
  return true;
}

void Ldl::Solve(double* x) const {
  double* w = work_.data();
  for (int k = 0; k < n_; ++k) w[k] = x[perm_[k]];
  for (int j = 0; j < n_; ++j)
    for (int p = lp_[j]; p < lp_[j + 1]; ++p) w[li_[p]] -= lx_[p] * w[j];
  for (int j = 0; j < n_; ++j) w[j] /= d_[j];
  for (int j = n_ - 1; j >= 0; --j)
    for (int p = lp_[j]; p < lp_[j + 1]; ++p) w[j] -= lx_[p] * w[li_[p]];
  for (int k = 0; k < n_; ++k) x[perm_[k]] = w[k];
}

}  // namespace smatwin
