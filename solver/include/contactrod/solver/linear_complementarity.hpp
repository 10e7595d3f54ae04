#pragma once
// The mixed linear complementarity problem of one Josephy-Newton step of the contact solve (contact_solver.cpp):
// the contact equations linearised at the present iterate, with the complementarity kept exact instead of
// linearised (Josephy 1979; Facchinei & Pang, Finite-Dimensional Variational Inequalities, 2003, §7.3).
//
// Unknowns x = (u, v): u (free_count of them) without bounds, v paired with the last rows. Find x such that
//   r = q + M x,   r_i = 0 for the first free_count rows,
//   w = a + v >= 0,  h = r_(free_count + j) >= 0,  w_j h_j = 0   for every pair j.
// In the contact solve u are the six base unknowns, the rows their tip balance, v the changes of the contact
// forces of the nodes that hold a Jacobian column, a their present forces and h their linearised gaps.
#include <Eigen/Core>

namespace contactrod {

struct MixedComplementarityStep {
  bool solved = false;
  Eigen::VectorXd x;
  int pivots = 0;      ///< active-set changes taken
  bool lemke = false;  ///< the pivoting started from Lemke's active set (16 pairs or more, or after a cycle)
};

/// Solves the mixed LCP by primal-dual active-set pivoting (a pair is closed, h = 0, or open, w = 0): each
/// pivot solves the square linear system of the guessed set, opens the closed pairs whose w came out negative
/// and closes the open pairs whose h came out negative. Exact, in finitely many pivots, when M's pair block is
/// a well-conditioned P-matrix near the solution, as a rod pressed against a wall gives. Far from it (a cold
/// contact solve, 40-odd pairs) flipping every violated pair at once can cycle. Lemke's complementary
/// pivoting on the pairs (the free unknowns eliminated; it ends for P-matrices) then finds the active set,
/// and the pivoting starts again from it, which solves its system and checks it; a problem of 16 pairs or
/// more starts from Lemke's active set at once. `solved` is false when neither
/// finds a solution, or the system of a guessed set is singular (the caller then takes another step). The
/// starting guess closes the pairs with a_j > q_j (the min function's choice of the present iterate).
MixedComplementarityStep solveMixedComplementarity(const Eigen::MatrixXd& M, const Eigen::VectorXd& q,
                                                   const Eigen::VectorXd& a, int free_count);

}  // namespace contactrod
