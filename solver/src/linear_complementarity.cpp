// Primal-dual active-set pivoting for the small mixed LCP of a Josephy-Newton step (linear_complementarity.hpp),
// with Lemke's method to find the active set where the pivoting cycles.
#include "contactrod/solver/linear_complementarity.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <vector>

namespace contactrod {
namespace {

enum class Pivoting { Solved, Stopped, Singular };

/// Lemke's complementary pivoting (Cottle, Pang & Stone, The Linear Complementarity Problem, 1992, §4.4) on
/// the pairs of the mixed LCP, after the free unknowns are eliminated: with v = w - a,
///   h = qh + S w,   S = M_pp - M_pf M_ff^-1 M_fp,   qh = q_p - M_pf M_ff^-1 q_f - S a.
/// Find w >= 0, h >= 0, w.h = 0. The artificial variable z0 with covering vector 1 makes h = qh + z0 >= 0
/// feasible; each pivot brings in the complement of the variable that left, until z0 leaves. It ends for
/// P-matrices (a rod's linearised contact compliance), each pivot a rank-one update of the p x 2p tableau.
/// Returns the closed pairs (w basic) of the solution it finds, or an empty vector (a ray, a singular
/// M_ff, or too many pivots).
std::vector<char> lemkeClosedPairs(const Eigen::MatrixXd& M, const Eigen::VectorXd& q, const Eigen::VectorXd& a,
                                   int f) {
  const int k = static_cast<int>(M.cols()), p = k - f;
  Eigen::MatrixXd S = M.bottomRightCorner(p, p);
  Eigen::VectorXd qh = q.tail(p);
  if (f > 0) {
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(M.topLeftCorner(f, f));
    if (!lu.isInvertible()) return {};
    S -= M.bottomLeftCorner(p, f) * lu.solve(M.topRightCorner(f, p));
    qh -= M.bottomLeftCorner(p, f) * lu.solve(q.head(f));
  }
  qh -= S * a;
  std::vector<char> closed(static_cast<std::size_t>(p), 0);
  int r = 0;
  qh.minCoeff(&r);
  if (!(qh[r] < 0.0)) return closed;  // w = 0 solves it: every pair open
  // Tableau rows I h - S w - 1 z0 = qh; columns w_0..w_(p-1), h_0..h_(p-1), z0, then the right-hand side.
  const int z0 = 2 * p, rhs = 2 * p + 1;
  // Row-major: a pivot is p row operations.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> T(p, 2 * p + 2);
  T.leftCols(p) = -S;
  T.middleCols(p, p).setIdentity();
  T.col(z0).setConstant(-1.0);
  T.col(rhs) = qh;
  std::vector<int> basic(static_cast<std::size_t>(p));
  for (int i = 0; i < p; ++i) basic[static_cast<std::size_t>(i)] = p + i;
  auto pivot = [&](int row, int col) {
    T.row(row) /= T(row, col);
    for (int i = 0; i < p; ++i)
      if (i != row && T(i, col) != 0.0) T.row(i) -= T(i, col) * T.row(row);
    const int left = basic[static_cast<std::size_t>(row)];
    basic[static_cast<std::size_t>(row)] = col;
    return left;
  };
  const double tol = 1e-12 * std::max(1.0, S.lpNorm<Eigen::Infinity>());
  int entering = pivot(r, z0) - p;  // z0 in, h_r out: its complement w_r enters next
  for (int step = 0; step < 10 * p + 10; ++step) {
    int row = -1;
    double best = 0.0;
    for (int i = 0; i < p; ++i) {  // ratio test; on a tie z0 leaves, which ends the method
      const double t = T(i, entering);
      if (!(t > tol)) continue;
      const double ratio = T(i, rhs) / t;
      if (row < 0 || ratio < best - tol || (ratio <= best + tol && basic[static_cast<std::size_t>(i)] == z0)) {
        row = i;
        best = ratio;
      }
    }
    if (row < 0) return {};  // a ray: no solution found this way
    const int left = pivot(row, entering);
    if (left == z0) {
      for (int i = 0; i < p; ++i)
        if (basic[static_cast<std::size_t>(i)] < p) closed[static_cast<std::size_t>(basic[static_cast<std::size_t>(i)])] = 1;
      return closed;
    }
    entering = left < p ? left + p : left - p;  // the complement of the variable that left
  }
  return {};
}

/// Primal-dual active-set pivoting from the guess in `closed` (solveMixedComplementarity).
class ActiveSetPivoting {
 public:
  ActiveSetPivoting(const Eigen::MatrixXd& M, const Eigen::VectorXd& q, const Eigen::VectorXd& a, int f,
                    MixedComplementarityStep& out)
      : M_(M), q_(q), a_(a), f_(f), k_(static_cast<int>(M.cols())), p_(k_ - f), out_(out), S_(k_, k_), rhs_(k_) {
    // Signs are tested against rounding of the data's size: a pair that is violated by less stays as it is.
    eps_ = 1e-13 * std::max({1.0, q.lpNorm<Eigen::Infinity>(), a.size() ? a.lpNorm<Eigen::Infinity>() : 0.0});
    closed_.resize(static_cast<std::size_t>(p_));
    for (int j = 0; j < p_; ++j) closed_[static_cast<std::size_t>(j)] = a[j] > q[f + j];
    unknown_.reserve(static_cast<std::size_t>(k_));
    out_.x.resize(k_);
  }

  /// Solved, Stopped (a guess came back, or 4p + 4 pivots), Singular.
  Pivoting run() {
    seen_.clear();
    for (int pivot = 0; pivot <= 4 * p_ + 4; ++pivot) {
      if (std::find(seen_.begin(), seen_.end(), closed_) != seen_.end()) return Pivoting::Stopped;  // cycling
      seen_.push_back(closed_);
      if (!solveGuess()) return Pivoting::Singular;
      if (!flipViolated()) return Pivoting::Solved;
      ++out_.pivots;
    }
    return Pivoting::Stopped;
  }

  /// Lemke's active set as the guess; false when Lemke's method found none.
  bool startFromLemke() {
    std::vector<char> lemke = lemkeClosedPairs(M_, q_, a_, f_);
    if (lemke.empty()) return false;
    out_.lemke = true;
    closed_ = std::move(lemke);
    return true;
  }

 private:
  /// The system of the present guess, solved into out_.x; false when it is singular. An open pair has
  /// w = 0: its v = -a is known and moves to the right-hand side. The free rows and the closed pairs' rows
  /// (h = 0) are the square system in the free and closed unknowns, which is all that is factorised: in a
  /// cold contact solve most of the 40-odd pairs are open, and the full k x k system with identity rows
  /// took a third to a half of the cold solves (docs/development-log.md, session 18).
  bool solveGuess() {
    unknown_.clear();
    for (int r = 0; r < k_; ++r)
      if (r < f_ || closed_[static_cast<std::size_t>(r - f_)]) unknown_.push_back(r);
      else out_.x[r] = -a_[r - f_];
    const int n = static_cast<int>(unknown_.size());
    for (int i = 0; i < n; ++i) {
      const int r = unknown_[static_cast<std::size_t>(i)];
      rhs_[i] = -q_[r];
      for (int c = f_; c < k_; ++c)
        if (!closed_[static_cast<std::size_t>(c - f_)]) rhs_[i] -= M_(r, c) * out_.x[c];
      for (int j = 0; j < n; ++j) S_(i, j) = M_(r, unknown_[static_cast<std::size_t>(j)]);
    }
    if (n > 0) {
      const Eigen::FullPivLU<Eigen::MatrixXd> lu(S_.topLeftCorner(n, n));
      if (!lu.isInvertible()) return false;
      const Eigen::VectorXd y = lu.solve(rhs_.head(n));
      for (int i = 0; i < n; ++i) out_.x[unknown_[static_cast<std::size_t>(i)]] = y[i];
    }
    return true;
  }

  /// Opens the closed pairs whose w came out negative and closes the open ones whose h did; false when
  /// none did (the guess is the solution).
  bool flipViolated() {
    const Eigen::VectorXd r = q_ + M_ * out_.x;
    bool changed = false;
    for (int j = 0; j < p_; ++j) {
      char& c = closed_[static_cast<std::size_t>(j)];
      if (c && a_[j] + out_.x[f_ + j] < -eps_) c = 0, changed = true;
      else if (!c && r[f_ + j] < -eps_) c = 1, changed = true;
    }
    return changed;
  }

  const Eigen::MatrixXd& M_;
  const Eigen::VectorXd& q_;
  const Eigen::VectorXd& a_;
  const int f_, k_, p_;
  MixedComplementarityStep& out_;
  double eps_ = 0.0;
  std::vector<char> closed_;
  std::vector<std::vector<char>> seen_;
  std::vector<int> unknown_;  // the rows and columns of the square system: the free ones, then the closed pairs
  Eigen::MatrixXd S_;         // its top-left n x n block is the system of the present guess
  Eigen::VectorXd rhs_;
};

}  // namespace

MixedComplementarityStep solveMixedComplementarity(const Eigen::MatrixXd& M, const Eigen::VectorXd& q,
                                                   const Eigen::VectorXd& a, int free_count) {
  const int k = static_cast<int>(M.cols()), p = k - free_count;
  MixedComplementarityStep out;
  if (M.rows() != k || q.size() != k || a.size() != p || p < 0) return out;
  ActiveSetPivoting pivoting(M, q, a, free_count, out);
  // A large problem (a cold solve's, every penetrating node closed) starts from Lemke's active set: a
  // Lemke pivot is a rank-one update of its tableau, a pivot above a factorisation, and from a start of
  // 40-odd closed pairs the pivoting took 10–16 of them (the cold last steps of case 1 and case 2 by 1.3
  // and 1.5 M instructions fewer, session 19; the same results to the digits the drivers print).
  constexpr int kLemkeFirst = 16;
  const bool lemke_first = p >= kLemkeFirst;
  if (lemke_first) pivoting.startFromLemke();
  Pivoting result = pivoting.run();
  // Far from a solution (a cold contact solve, 40-odd pairs) flipping every violated pair at once can
  // cycle: case 1's cold fifth step did after 20 pivots over 44 pairs in three of its iterations, and took
  // six 47-column Jacobians instead of three (docs/development-log.md, session 19). Lemke's method finds
  // the active set there; the pivoting then solves its system, which checks it.
  if (result == Pivoting::Stopped && !lemke_first && pivoting.startFromLemke()) result = pivoting.run();
  out.solved = result == Pivoting::Solved && out.x.allFinite();
  return out;
}

}  // namespace contactrod
