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
  int solved = 0, pivoted = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int f = 3, p = 41, k = f + p;
    const Eigen::MatrixXd M = randomSpd(k, rng);
    Eigen::VectorXd q(k), a(p);
    for (int i = 0; i < k; ++i) q[i] = n(rng);
    for (int j = 0; j < p; ++j) a[j] = u(rng) < 0.5 ? 0.0 : u(rng);
    const MixedComplementarityStep step = solveMixedComplementarity(M, q, a, f);
    if (!step.solved) continue;
    ++solved;
    pivoted += step.pivots > 0;
    EXPECT_TRUE(solves(M, q, a, f, step.x, 1e-9)) << "trial " << trial;
  }
  EXPECT_GT(solved, 30) << solved;
  std::printf("  %d of 40 solved\n", solved);
  EXPECT_EQ(pivoted, solved);  // none is solved by its first guess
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
