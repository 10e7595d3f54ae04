// The contact solve (MODEL.md §6): semismooth Newton on the tip balance and the Fischer-Burmeister
// complementarity of every candidate node, with the shooting pass of shooting.hpp as its function.
#include <Eigen/LU>
#include <cmath>

#include "contactrod/solver/forward_solver.hpp"

namespace contactrod {
namespace {

/// phi(a, b) = a + b - sqrt(a^2 + b^2) vanishes exactly when a >= 0, b >= 0 and a b = 0: exact
/// complementarity, no smoothing. At (0, 0) an element of the generalised Jacobian is used.
struct FischerBurmeister {
  double phi, d_a, d_b;
};
FischerBurmeister fischerBurmeister(double a, double b) {
  const double r = std::hypot(a, b);
  if (r < 1e-300) return {0.0, 1.0 - M_SQRT1_2, 1.0 - M_SQRT1_2};
  return {a + b - r, 1.0 - a / r, 1.0 - b / r};
}

}  // namespace

ForwardSolver::Attempt ForwardSolver::newtonContact(const LoadCase& lc, const ShootingGrid& grid,
                                                    const ContactSet& contacts, WarmStart& st, PassRecord* record,
                                                    std::vector<double>& gaps) const {
  const int n = jetCables();
  if (n <= 1) return newtonContactWith<1>(lc, grid, contacts, st, record, gaps);
  if (n == 2) return newtonContactWith<2>(lc, grid, contacts, st, record, gaps);
  return newtonContactWith<4>(lc, grid, contacts, st, record, gaps);
}

// Unknowns z = (E0/F_s, M0/M_s, lambda/F_s); residuals R = (scaled tip balance, phi(lambda_i/F_s, g_i/L)).
// The Jacobian of the tip balance and the gaps comes from passes whose Jets carry six unknowns at a time.
template <int NC>
ForwardSolver::Attempt ForwardSolver::newtonContactWith(const LoadCase& lc, const ShootingGrid& grid,
                                                        const ContactSet& contacts, WarmStart& st,
                                                        PassRecord* record, std::vector<double>& gaps) const {
  constexpr int kLocal = 2 * NC;
  using V = ceres::Jet<double, kLocal>;
  using J = ceres::Jet<double, 6 + kLocal>;
  const int n = static_cast<int>(contacts.nodes().size()), m = 6 + n;
  const double L = robot_.length();
  Attempt a;

  Eigen::VectorXd z(m);
  z << st.E0 / force_scale_, st.M0 / moment_scale_, Eigen::Map<const Eigen::VectorXd>(st.contact_forces.data(), n) /
                                                         force_scale_;
  CableDirections dirs = st.directions;

  // Value pass: residual vector and gaps at z; false when the pass itself fails.
  auto evaluate = [&](const Eigen::VectorXd& zz, Eigen::VectorXd& R, std::vector<double>& g, CableDirections& d,
                      PassRecord* rec) -> bool {
    Vec3T<V> E0 = (zz.head<3>() * force_scale_).cast<V>(), M0 = (zz.segment<3>(3) * moment_scale_).cast<V>(), EL, ML;
    std::vector<V> forces(n), gv;
    for (int i = 0; i < n; ++i) forces[i] = V(zz[6 + i] * force_scale_);
    const PassOutput pass = shootWithContacts<0, kLocal>(robot_, grid, lc, d, contacts, forces, gv, E0, M0, EL, ML,
                                                         rec, options_.piece_tolerance);
    if (!pass.ok) {
      a.status = pass.failure;
      a.message = pass.message;
      return false;
    }
    d = pass.directions;
    a.piece_residual = pass.piece_residual;
    R.resize(m);
    g.resize(n);
    for (int i = 0; i < 3; ++i) {
      R[i] = (EL[i].a - lc.tip_force[i]) / force_scale_;
      R[3 + i] = (ML[i].a - lc.tip_moment[i]) / moment_scale_;
    }
    for (int i = 0; i < n; ++i) {
      g[i] = gv[i].a;
      R[6 + i] = fischerBurmeister(zz[6 + i], g[i] / L).phi;
    }
    return R.allFinite();
  };

  Eigen::VectorXd R;
  if (!evaluate(z, R, gaps, dirs, record)) return a;
  for (int it = 0; it <= options_.max_iterations; ++it) {
    a.iterations = it;
    a.residual = R.lpNorm<Eigen::Infinity>();
    if (a.residual < options_.tolerance) {
      a.converged = true;
      a.status = SolveStatus::Converged;
      st.E0 = z.head<3>() * force_scale_;
      st.M0 = z.segment<3>(3) * moment_scale_;
      st.contact_forces.resize(n);
      for (int i = 0; i < n; ++i) st.contact_forces[i] = z[6 + i] * force_scale_;
      st.directions = dirs;
      return a;
    }
    // Jacobian of (tip balance, g/L) with respect to z, six unknowns per pass. A node without force and
    // with an open gap has phi = 0 with the row e_i: its Newton step is exactly 0, so its column is never
    // needed. Only the base unknowns and the other nodes are differentiated.
    std::vector<int> columns = {0, 1, 2, 3, 4, 5};
    for (int i = 0; i < n; ++i)
      if (z[6 + i] > 0.0 || !(gaps[i] > 0.0)) columns.push_back(6 + i);
    const int mc = static_cast<int>(columns.size());
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(m, m);
    for (int c0 = 0; c0 < mc; c0 += 6) {
      Vec3T<J> E0, M0, EL, ML;
      std::vector<J> forces(n), gj;
      std::vector<int> slot(m, -1);
      for (int k = 0; k < 6 && c0 + k < mc; ++k) slot[columns[c0 + k]] = k;
      auto seed = [&](int index, double value, double scale) {
        J x(value * scale);
        if (slot[index] >= 0) x.v[slot[index]] = scale;
        return x;
      };
      for (int i = 0; i < 3; ++i) {
        E0[i] = seed(i, z[i], force_scale_);
        M0[i] = seed(3 + i, z[3 + i], moment_scale_);
      }
      for (int i = 0; i < n; ++i) forces[i] = seed(6 + i, z[6 + i], force_scale_);
      const PassOutput pass = shootWithContacts<6, 6 + kLocal>(robot_, grid, lc, dirs, contacts, forces, gj, E0, M0,
                                                               EL, ML, nullptr, options_.piece_tolerance);
      if (!pass.ok) {
        a.status = pass.failure;
        a.message = pass.message;
        return a;
      }
      for (int k = 0; k < 6 && c0 + k < mc; ++k) {
        const int col = columns[c0 + k];
        for (int i = 0; i < 3; ++i) {
          G(i, col) = EL[i].v[k] / force_scale_;
          G(3 + i, col) = ML[i].v[k] / moment_scale_;
        }
        for (int i = 0; i < n; ++i) G(6 + i, col) = gj[i].v[k] / L;
      }
    }
    // Chain rule through phi(a_i, b_i) with b_i = g_i / L.
    Eigen::MatrixXd Jphi = G;
    for (int i = 0; i < n; ++i) {
      const FischerBurmeister fb = fischerBurmeister(z[6 + i], gaps[i] / L);
      Jphi.row(6 + i) = fb.d_b * G.row(6 + i);
      Jphi(6 + i, 6 + i) += fb.d_a;
    }
    const Eigen::VectorXd step = -Jphi.fullPivLu().solve(R);
    if (!step.allFinite()) {
      a.status = SolveStatus::Diverged;
      a.message = "singular Jacobian of the contact problem";
      return a;
    }
    // Backtracking on the merit 1/2 |R|^2 (the Newton direction is a descent direction for it).
    const double merit = 0.5 * R.squaredNorm();
    double alpha = 1.0;
    bool accepted = false;
    for (int k = 0; k < 20 && !accepted; ++k, alpha *= 0.5) {
      const Eigen::VectorXd trial = z + alpha * step;
      Eigen::VectorXd Rt;
      std::vector<double> gt;
      CableDirections dt = dirs;
      if (!evaluate(trial, Rt, gt, dt, record)) continue;
      if (0.5 * Rt.squaredNorm() <= (1.0 - 1e-4 * alpha) * merit) {
        z = trial;
        R = Rt;
        gaps = gt;
        dirs = dt;
        accepted = true;
      }
    }
    if (!accepted) {
      a.status = SolveStatus::NotConverged;
      a.message = "the contact solve stalled (line search failed at residual " + std::to_string(a.residual) + ")";
      // Leave the record consistent with the last accepted iterate.
      evaluate(z, R, gaps, dirs, record);
      return a;
    }
  }
  a.status = SolveStatus::NotConverged;
  a.message = "no convergence of the contact solve in " + std::to_string(options_.max_iterations) + " iterations";
  return a;
}

void ForwardSolver::fillContacts(const ContactSet& contacts, const WarmStart& st, const std::vector<double>& gaps,
                                 Solution& sol) const {
  sol.contact_force = st.contact_forces;
  sol.contact_gap = gaps;
  sol.contacts.assign(contacts.walls().size(), {});
  for (std::size_t w = 0; w < contacts.walls().size(); ++w) {
    sol.contacts[w].id = contacts.walls()[w]->id();
    sol.contacts[w].min_gap = std::numeric_limits<double>::infinity();
  }
  std::vector<double> weight(contacts.walls().size(), 0.0);
  for (std::size_t i = 0; i < contacts.nodes().size(); ++i) {
    const ContactNode& node = contacts.nodes()[i];
    WallContact& c = sol.contacts[node.wall];
    c.min_gap = std::min(c.min_gap, gaps[i]);
    const double lambda = st.contact_forces[i];
    if (lambda <= 1e-9 * force_scale_) continue;  // complementarity leaves only rounding on open nodes
    Vec3 p = Vec3::Zero();
    for (const RodNode& rn : sol.nodes)
      if (std::abs(rn.s - node.s) < 1e-12) p = rn.position;
    c.force += lambda * contacts.walls()[node.wall]->query(p).normal;
    weight[node.wall] += lambda;
    c.location += lambda * node.s;
    c.extent_min = c.active_nodes == 0 ? node.s : std::min(c.extent_min, node.s);
    c.extent_max = c.active_nodes == 0 ? node.s : std::max(c.extent_max, node.s);
    ++c.active_nodes;
  }
  for (std::size_t w = 0; w < sol.contacts.size(); ++w) {
    WallContact& c = sol.contacts[w];
    c.magnitude = c.force.norm();
    if (weight[w] > 0.0) c.location /= weight[w];
  }
}

}  // namespace contactrod
