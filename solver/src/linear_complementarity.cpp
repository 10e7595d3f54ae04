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
  std::vector<int> unknown;  // the rows and columns of the square system: the free ones, then the closed pairs
  unknown.reserve(static_cast<std::size_t>(k));
  out.x.resize(k);
  Eigen::MatrixXd S(k, k);  // its top-left n x n block is the system of the present guess
  Eigen::VectorXd rhs(k);
  for (int pivot = 0; pivot <= 4 * p + 4; ++pivot) {
    if (std::find(seen.begin(), seen.end(), closed) != seen.end()) return out;  // cycling
    seen.push_back(closed);
    // The system of this guess. An open pair has w = 0: its v = -a is known and moves to the right-hand
    // side. The free rows and the closed pairs' rows (h = 0) are the square system in the free and closed
    // unknowns, which is all that is factorised: in a cold contact solve most of the 40-odd pairs are
    // open, and the full k x k system with identity rows took a third to a half of the cold solves
    // (docs/development-log.md, session 18).
    unknown.clear();
    for (int r = 0; r < k; ++r)
      if (r < f || closed[static_cast<std::size_t>(r - f)]) unknown.push_back(r);
      else out.x[r] = -a[r - f];
    const int n = static_cast<int>(unknown.size());
    for (int i = 0; i < n; ++i) {
      const int r = unknown[static_cast<std::size_t>(i)];
      rhs[i] = -q[r];
      for (int c = f; c < k; ++c)
        if (!closed[static_cast<std::size_t>(c - f)]) rhs[i] -= M(r, c) * out.x[c];
      for (int j = 0; j < n; ++j) S(i, j) = M(r, unknown[static_cast<std::size_t>(j)]);
    }
    if (n > 0) {
      const Eigen::FullPivLU<Eigen::MatrixXd> lu(S.topLeftCorner(n, n));
      if (!lu.isInvertible()) return out;
      const Eigen::VectorXd y = lu.solve(rhs.head(n));
      for (int i = 0; i < n; ++i) out.x[unknown[static_cast<std::size_t>(i)]] = y[i];
    }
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
