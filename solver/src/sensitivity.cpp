// Derivatives of a converged equilibrium with respect to uncertain model quantities (MODEL.md §8), by the
// implicit-function theorem: with z_A the scaled base unknowns and the loaded nodes' forces, and F_A the
// scaled tip balance and the loaded nodes' gaps, F_A(z_A, theta) = 0 along the solution, so
//   dz_A/dtheta = -(dF_A/dz_A)^-1 dF_A/dtheta,   dp(L)/dtheta = dp/dz_A dz_A/dtheta + dp/dtheta.
// All partial derivatives come from differentiated shooting passes (automatic, exact to rounding); the cable
// pieces' directions d_j follow the same way, dd_j/dtheta = dd_j/dz_A dz_A/dtheta + dd_j/dtheta.
#include <Eigen/LU>

#include "contactrod/solver/forward_solver.hpp"

namespace contactrod {

Sensitivity ForwardSolver::sensitivity(const LoadCase& lc, const WarmStart& solved, const ContactSet* contacts,
                                       const ParameterSeeds& seeds, int parameters) const {
  const ContactSet none;
  const ContactSet& set = contacts ? *contacts : none;
  const int n = jetCables();
  if (n <= 1) return sensitivityWith<1>(lc, solved, set, seeds, parameters);
  if (n == 2) return sensitivityWith<2>(lc, solved, set, seeds, parameters);
  return sensitivityWith<4>(lc, solved, set, seeds, parameters);
}

template <int NC>
Sensitivity ForwardSolver::sensitivityWith(const LoadCase& lc, const WarmStart& solved, const ContactSet& contacts,
                                           const ParameterSeeds& seeds, int parameters) const {
  Sensitivity out;
  const int n = static_cast<int>(contacts.nodes().size()), m = 6 + n;
  if (!solved.valid || (n > 0 && static_cast<int>(solved.contact_forces.size()) != n)) {
    out.message = "the sensitivity needs the converged state of the same contact set";
    return out;
  }
  Eigen::VectorXd z = Eigen::VectorXd::Zero(m);
  z << solved.E0 / force_scale_, solved.M0 / moment_scale_,
      Eigen::Map<const Eigen::VectorXd>(solved.contact_forces.data(), n) / force_scale_;
  // z_A: the base unknowns and the loaded nodes; then the parameter columns. In a planar state only the
  // in-plane base unknowns (differentiation.cpp, planarColumns): the in-plane equations do not depend on
  // the out-of-plane unknowns, nor these on in-plane quantities, whose derivatives stay zero.
  // The grid of the solve's solution: its loaded nodes are the contact breakpoints (contact_solver.cpp).
  const ShootingGrid grid = contactGrid(lc, contacts, loadedNodes(z, n));
  std::vector<int> columns;
  Eigen::MatrixXd rows;
  std::vector<Eigen::MatrixXd> direction_rows;
  Attempt attempt;
  for (bool try_planar : {NC == 1 && planarColumns(lc, z, {}, &seeds), false}) {
    columns = try_planar ? inPlaneBase() : std::vector<int>{0, 1, 2, 3, 4, 5};
    for (int i = 0; i < n; ++i)
      if (z[6 + i] > 0.0) columns.push_back(6 + i);
    for (int p = 0; p < parameters; ++p) columns.push_back(m + p);
    bool planar_passes = false;
    if (!differentiate<NC>(lc, grid, contacts, solved.directions, z, columns, &seeds, rows, attempt, nullptr,
                           &planar_passes, &direction_rows)) {
      out.message = "differentiated pass failed: " + attempt.message;
      return out;
    }
    if (planar_passes || !try_planar) break;  // a state found off the plane takes every base column
  }
  return sensitivityFromRows(rows, columns, z, parameters, &direction_rows);
}

Sensitivity ForwardSolver::sensitivityFromRows(const Eigen::MatrixXd& rows, const std::vector<int>& columns,
                                               const Eigen::VectorXd& z, int parameters,
                                               const std::vector<Eigen::MatrixXd>* direction_rows) const {
  Sensitivity out;
  const int m = static_cast<int>(z.size()), mc = static_cast<int>(columns.size()) - parameters;
  // z_A: the base columns and the loaded nodes' columns; their equations are the rows of the same indices
  // (tip balance 0..5, gap rows of the loaded nodes).
  std::vector<int> unknowns;
  for (int c = 0; c < mc; ++c)
    if (columns[c] < 6 || z[columns[c]] > 0.0) unknowns.push_back(c);
  const int k = static_cast<int>(unknowns.size());
  Eigen::MatrixXd A(k, k), B(k, parameters), P(3, k), T(3, k);
  for (int r = 0; r < k; ++r) {
    for (int c = 0; c < k; ++c) A(r, c) = rows(columns[unknowns[r]], unknowns[c]);
    B.row(r) = rows.row(columns[unknowns[r]]).segment(mc, parameters);
  }
  // Below F (m rows): the tip position (3) and the tip's tangent (3).
  for (int c = 0; c < k; ++c) {
    P.col(c) = rows.middleRows(m, 3).col(unknowns[c]);
    T.col(c) = rows.middleRows(m + 3, 3).col(unknowns[c]);
  }
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
  if (lu.rank() < k) {
    out.message = "the equilibrium is singular (rank " + std::to_string(lu.rank()) + " of " + std::to_string(k) + ")";
    return out;
  }
  const Eigen::MatrixXd X = -lu.solve(B);
  out.tip_position = rows.middleRows(m, 3).middleCols(mc, parameters) + P * X;
  out.tip_axis = rows.middleRows(m + 3, 3).middleCols(mc, parameters) + T * X;
  const int n = m - 6;
  out.contact_force = Eigen::MatrixXd::Zero(n, parameters);
  out.base = Eigen::MatrixXd::Zero(6, parameters);
  for (int r = 0; r < k; ++r) {
    const int c = columns[unknowns[r]];
    if (c < 3) {
      out.base.row(c) = force_scale_ * X.row(r);
    } else if (c < 6) {
      out.base.row(c) = moment_scale_ * X.row(r);
    } else {
      out.contact_force.row(c - 6) = force_scale_ * X.row(r);
    }
  }
  // The pieces' directions: d/dtheta = partial d/dtheta + d/dz_A dz_A/dtheta, as for the tip.
  if (direction_rows)
    for (const Eigen::MatrixXd& D : *direction_rows) {
      Eigen::MatrixXd S = D.middleCols(mc, parameters);
      for (int c = 0; c < k; ++c) S += D.col(unknowns[c]) * X.row(c);
      out.directions.push_back(std::move(S));
    }
  out.ok = out.tip_position.allFinite() && out.tip_axis.allFinite() && out.contact_force.allFinite() &&
           out.base.allFinite();
  if (!out.ok) out.message = "non-finite derivatives";
  return out;
}

std::vector<Eigen::VectorXd> directionChange(const Sensitivity& s, const Eigen::VectorXd& v,
                                             const CableDirections& directions) {
  std::vector<Eigen::VectorXd> out(directions.size());
  if (s.directions.size() != directions.size()) return out;
  for (std::size_t c = 0; c < directions.size(); ++c)
    if (s.directions[c].rows() == static_cast<Eigen::Index>(3 * directions[c].size())) out[c] = s.directions[c] * v;
  return out;
}

}  // namespace contactrod
