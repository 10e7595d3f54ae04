// Primal-dual active-set pivoting for the small mixed LCP of a Josephy-Newton step (linear_complementarity.hpp).
#include "contactrod/solver/linear_complementarity.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <vector>

namespace contactrod {

MixedComplementarityStep solveMixedComplementarity(const Eigen::MatrixXd& M, const Eigen::VectorXd& q,
                                                   const Eigen::VectorXd& a, int free_count) {
  const int k = static_cast<int>(M.cols()), f = free_count, p = k - f;
  MixedComplementarityStep out;
  if (M.rows() != k || q.size() != k || a.size() != p || p < 0) return out;
  // Signs are tested against rounding of the data's size: a pair that is violated by less stays as it is.
  const double eps = 1e-13 * std::max({1.0, q.lpNorm<Eigen::Infinity>(), a.size() ? a.lpNorm<Eigen::Infinity>() : 0.0});
  std::vector<char> closed(static_cast<std::size_t>(p));
  for (int j = 0; j < p; ++j) closed[static_cast<std::size_t>(j)] = a[j] > q[f + j];
  std::vector<std::vector<char>> seen;
  Eigen::MatrixXd S(k, k);
  Eigen::VectorXd rhs(k);
  for (int pivot = 0; pivot <= 4 * p + 4; ++pivot) {
    if (std::find(seen.begin(), seen.end(), closed) != seen.end()) return out;  // cycling
    seen.push_back(closed);
    // The square system of this guess: the free rows and closed pairs' rows vanish; open pairs have w = 0.
    for (int r = 0; r < k; ++r) {
      if (r < f || closed[static_cast<std::size_t>(r - f)]) {
        S.row(r) = M.row(r);
        rhs[r] = -q[r];
      } else {
        S.row(r).setZero();
        S(r, r) = 1.0;
        rhs[r] = -a[r - f];
      }
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(S);
    if (!lu.isInvertible()) return out;
    out.x = lu.solve(rhs);
    const Eigen::VectorXd r = q + M * out.x;
    bool changed = false;
    for (int j = 0; j < p; ++j) {
      char& c = closed[static_cast<std::size_t>(j)];
      if (c && a[j] + out.x[f + j] < -eps) c = 0, changed = true;
      else if (!c && r[f + j] < -eps) c = 1, changed = true;
    }
    if (!changed) {
      out.solved = out.x.allFinite();
      return out;
    }
    ++out.pivots;
  }
  return out;
}

}  // namespace contactrod
