// Sparse LDL^T: AMD order from Eigen once, then Davis' LDL symbolic/numeric without allocation.
#include "ldl.hpp"

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>

namespace smatwin {

void Ldl::Analyze(const Csc &a) {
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

bool Ldl::Factor(const Csc &a) {
  // Raw pointers: no aliasing through the vectors' bookkeeping in the hot loops.
  const int n = n_;
  const int *ap = a.p.data(), *ai = a.i.data(), *perm = perm_.data(), *pinv = pinv_.data();
  const int *lp = lp_.data(), *parent = parent_.data();
  const double *ax = a.x.data();
  int *flag = flag_.data(), *lnz = lnz_.data(), *pattern = pattern_.data(), *li = li_.data();
  double *y = y_.data(), *lx = lx_.data(), *d = d_.data();
  for (int k = 0; k < n; ++k) {
    y[k] = 0.0;
    int top = n;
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
    double dk = y[k];
    y[k] = 0.0;
    for (; top < n; ++top) {
      const int i = pattern[top];
      const double yi = y[i];
      y[i] = 0.0;
      const int p2 = lp[i] + lnz[i];
      for (int p = lp[i]; p < p2; ++p) y[li[p]] -= lx[p] * yi;
      const double l_ki = yi / d[i];
      dk -= l_ki * yi;
      li[p2] = k;
      lx[p2] = l_ki;
      lnz[i]++;
    }
    d[k] = dk;
    if (dk == 0.0 || !(dk == dk)) return false;
  }
  return true;
}

void Ldl::Solve(double *x) const {
  const int n = n_;
  const int *lp = lp_.data(), *li = li_.data(), *perm = perm_.data();
  const double *lx = lx_.data(), *d = d_.data();
  double *w = work_.data();
  for (int k = 0; k < n; ++k) w[k] = x[perm[k]];
  for (int j = 0; j < n; ++j) {
    const double wj = w[j];
    for (int p = lp[j]; p < lp[j + 1]; ++p) w[li[p]] -= lx[p] * wj;
  }
  for (int j = 0; j < n; ++j) w[j] /= d[j];
  for (int j = n - 1; j >= 0; --j) {
    double wj = w[j];
    for (int p = lp[j]; p < lp[j + 1]; ++p) wj -= lx[p] * w[li[p]];
    w[j] = wj;
  }
  for (int k = 0; k < n; ++k) x[perm[k]] = w[k];
}

}  // namespace smatwin
