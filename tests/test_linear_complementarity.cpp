// The mixed LCP of a Josephy-Newton contact step (solver/linear_complementarity.hpp) against enumeration of
// every active set, on problems with a unique solution (symmetric positive definite M).
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cstdio>
#include <random>

#include "contactrod/solver/linear_complementarity.hpp"

namespace contactrod {
namespace {

/// True when x solves the mixed LCP (M, q, a, f) to `tol`.
bool solves(const Eigen::MatrixXd& M, const Eigen::VectorXd& q, const Eigen::VectorXd& a, int f,
            const Eigen::VectorXd& x, double tol) {
  const Eigen::VectorXd r = q + M * x;
  for (int i = 0; i < f; ++i)
    if (std::abs(r[i]) > tol) return false;
  for (int j = 0; j < a.size(); ++j) {
    const double w = a[j] + x[f + j], h = r[f + j];
    if (w < -tol || h < -tol || std::abs(w * h) > tol) return false;
  }
  return true;
}

/// The reference: try all 2^p sets of closed pairs, keep the one whose solution satisfies every condition.
Eigen::VectorXd enumerate(const Eigen::MatrixXd& M, const Eigen::VectorXd& q, const Eigen::VectorXd& a, int f) {
  const int k = static_cast<int>(M.cols()), p = k - f;
  for (int set = 0; set < (1 << p); ++set) {
    Eigen::MatrixXd S = M;
    Eigen::VectorXd rhs = -q;
    for (int j = 0; j < p; ++j)
      if (!(set & (1 << j))) {
        S.row(f + j).setZero();
        S(f + j, f + j) = 1.0;
        rhs[f + j] = -a[j];
      }
    const Eigen::VectorXd x = S.fullPivLu().solve(rhs);
    if (solves(M, q, a, f, x, 1e-10)) return x;
  }
  return {};
}

Eigen::MatrixXd randomSpd(int k, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd B(k, k);
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) B(i, j) = n(rng);
  return B * B.transpose() + 0.5 * Eigen::MatrixXd::Identity(k, k);
}

TEST(MixedComplementarity, AgreesWithEnumerationOfEveryActiveSet) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int nontrivial = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int f = trial % 4 == 0 ? 0 : 6, p = 1 + trial % 7, k = f + p;
    const Eigen::MatrixXd M = randomSpd(k, rng);
    Eigen::VectorXd q(k), a(p);
    for (int i = 0; i < k; ++i) q[i] = n(rng);
    for (int j = 0; j < p; ++j) a[j] = u(rng) < 0.5 ? 0.0 : u(rng);
    const Eigen::VectorXd reference = enumerate(M, q, a, f);
    ASSERT_EQ(reference.size(), k) << "trial " << trial << ": SPD problems have a solution";
    const MixedComplementarityStep step = solveMixedComplementarity(M, q, a, f);
    if (!step.solved) continue;  // pivoting may give up (then the contact solve takes its own step), never lie
    EXPECT_TRUE(solves(M, q, a, f, step.x, 1e-10)) << "trial " << trial;
    EXPECT_LT((step.x - reference).lpNorm<Eigen::Infinity>(), 1e-9) << "trial " << trial;
    nontrivial += step.pivots > 0;
  }
  EXPECT_GT(nontrivial, 50);  // the set changed in many of them: the pivoting itself is exercised
}

TEST(MixedComplementarity, SolvesProblemsOfAColdContactSolvesSize) {
  // A cold contact solve of case 1 starts with 41 penetrating nodes and three in-plane base unknowns. Too
  // many pairs to enumerate: the conditions themselves are the reference (an SPD M has one solution).
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int solved = 0, from_lemke = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int f = 3, p = 41, k = f + p;
    const Eigen::MatrixXd M = randomSpd(k, rng);
    Eigen::VectorXd q(k), a(p);
    for (int i = 0; i < k; ++i) q[i] = n(rng);
    for (int j = 0; j < p; ++j) a[j] = u(rng) < 0.5 ? 0.0 : u(rng);
    const MixedComplementarityStep step = solveMixedComplementarity(M, q, a, f);
    if (!step.solved) continue;
    ++solved;
    from_lemke += step.lemke;
    EXPECT_TRUE(solves(M, q, a, f, step.x, 1e-9)) << "trial " << trial;
  }
  EXPECT_EQ(solved, 40);  // an SPD M has one solution
  std::printf("  %d of 40 solved\n", solved);
  EXPECT_EQ(from_lemke, solved);  // 41 pairs: each starts from Lemke's active set
}

/// A cold contact solve's LCP, in the shape of case 1's fifth step: `p` nodes, the first `corner` of them on
/// a corner at 0.74-0.82 L of a cantilever and the others on a wall at 0.95-1.0 L whose normal is at
/// `angle` to the corner's, all starting unloaded and penetrating most near the corner, and three free
/// unknowns. The gaps' compliance is the Euler-Bernoulli cantilever's, min(s_i, s_j)^2 (3 max - min) / 6
/// times n_i . n_j: symmetric, positive definite and ill-conditioned, as neighbouring nodes respond nearly
/// alike. A skew part (friction makes the linearisation unsymmetric) and the free unknowns' skew coupling
/// keep the symmetric part positive definite, so M is a P-matrix and the problem has one solution.
struct ColdContactProblem {
  Eigen::MatrixXd M;
  Eigen::VectorXd q, a;
  static constexpr int f = 3;
};
ColdContactProblem coldContactProblem(int p, int corner, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int f = ColdContactProblem::f, k = f + p;
  const double angle = 3.0 * u(rng), skew = 0.3 * u(rng), depth = u(rng);
  Eigen::VectorXd s(p);
  Eigen::MatrixXd normal(p, 2);
  for (int i = 0; i < p; ++i) {
    const bool wall = i >= corner;
    s[i] = wall ? 0.95 + 0.05 * (i - corner) / (p - corner) : 0.74 + 0.08 * i / corner;
    normal.row(i) << (wall ? std::cos(angle) : 1.0), (wall ? std::sin(angle) : 0.0);
  }
  ColdContactProblem c;
  c.M = Eigen::MatrixXd::Identity(k, k);
  for (int i = 0; i < p; ++i)
    for (int j = 0; j < p; ++j) {
      const double lo = std::min(s[i], s[j]), hi = std::max(s[i], s[j]);
      c.M(f + i, f + j) = lo * lo * (3.0 * hi - lo) / 6.0 * normal.row(i).dot(normal.row(j)) +
                          skew * (s[i] - s[j]) * lo * lo + (i == j ? 1e-6 : 0.0);
    }
  for (int i = 0; i < f; ++i)
    for (int j = 0; j < p; ++j) {
      const double coupling = 0.1 * n(rng);
      c.M(i, f + j) = coupling;
      c.M(f + j, i) = -coupling;
    }
  c.q.resize(k);
  for (int i = 0; i < f; ++i) c.q[i] = 0.1 * n(rng);
  for (int i = 0; i < p; ++i) c.q[f + i] = -depth * (1.0 - 5.0 * std::abs(s[i] - 0.78)) + 0.01 * n(rng);
  c.a = Eigen::VectorXd::Zero(p);
  return c;
}

/// Solves 100 such problems; returns how many started from Lemke's active set.
int solveColdContactProblems(int p, int corner) {
  std::mt19937 rng(5);
  int lemke = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const ColdContactProblem c = coldContactProblem(p, corner, rng);
    const MixedComplementarityStep step = solveMixedComplementarity(c.M, c.q, c.a, c.f);
    EXPECT_TRUE(step.solved) << "p = " << p << ", trial " << trial << ", " << step.pivots << " pivots";
    if (step.solved) {
      EXPECT_TRUE(solves(c.M, c.q, c.a, c.f, step.x, 1e-9)) << "p = " << p << ", trial " << trial;
    }
    lemke += step.lemke;
  }
  return lemke;
}

TEST(MixedComplementarity, SolvesColdContactProblemsWherePivotingAllAtOnceFails) {
  // Flipping every violated pair at once cycles (or runs out of pivots) on some of these problems, as in
  // three iterations of case 1's cold fifth step: of twelve pairs, in 17 of 100 here. From there Lemke's
  // method finds the active set (it ends for P-matrices). Problems of 44 pairs (the fifth step's) start from
  // it at once; flipping all at once, 81 of 100 of them cycled or ran out of pivots. Every problem is solved.
  const int small = solveColdContactProblems(12, 8), large = solveColdContactProblems(44, 29);
  std::printf("  every problem solved; from Lemke's active set: %d of 100 of 12 pairs, %d of 100 of 44\n", small,
              large);
  EXPECT_GT(small, 5);  // the small problems do exercise the fallback
  EXPECT_EQ(large, 100);
}

TEST(MixedComplementarity, MovesAForceToTheNeighbourInOnePivot) {
  // Two neighbouring nodes on one obstacle: node 0 holds the force, node 1 has closed (negative gap). Held both
  // at g = 0, node 0 would pull (negative force), so the solution opens it and loads node 1.
  Eigen::MatrixXd M(2, 2);
  M << 1.0, 0.9, 0.9, 1.0;  // gaps respond to both forces almost alike (0.08 mm apart)
  const Eigen::VectorXd q = (Eigen::VectorXd(2) << 0.0, -0.1).finished();  // g0 = 0, g1 = -0.1
  const Eigen::VectorXd a = (Eigen::VectorXd(2) << 0.01, 0.0).finished();  // lambda0 = 0.01, lambda1 = 0
  const MixedComplementarityStep step = solveMixedComplementarity(M, q, a, 0);
  ASSERT_TRUE(step.solved);
  EXPECT_EQ(step.pivots, 1);
  EXPECT_DOUBLE_EQ(a[0] + step.x[0], 0.0);              // node 0 opened exactly
  // Node 1 closes its gap while node 0's force leaves: 0.9 (-0.01) + dlambda1 = 0.1.
  EXPECT_NEAR(a[1] + step.x[1], 0.1 + 0.9 * 0.01, 1e-15);
  EXPECT_NEAR((q + M * step.x)[0], -0.01 + 0.9 * (0.1 + 0.9 * 0.01), 1e-15);  // node 0's gap opened
  EXPECT_TRUE(solves(M, q, a, 0, step.x, 1e-14));
}

TEST(MixedComplementarity, ASingularSystemIsReportedNotSolved) {
  const Eigen::MatrixXd M = Eigen::MatrixXd::Zero(3, 3);
  const Eigen::VectorXd q = Eigen::VectorXd::Ones(3), a = Eigen::VectorXd::Zero(1);
  EXPECT_FALSE(solveMixedComplementarity(M, q, a, 2).solved);
}

}  // namespace
}  // namespace contactrod
