#pragma once
// Sectional constitutive law of one portion (MODEL.md §3, §4), written for double and Jet.
#include <memory>

#include "contactrod/model/material.hpp"
#include "contactrod/model/scalar.hpp"

namespace contactrod {

/// Linear-elastic stiffnesses of a portion plus an optional nonlinear bending law about body y.
/// The rod's reference line is the tube axis; the section centroid may be offset from it by c (cut
/// portions of a notched tube). With the stretch of the centroid line v_c = v + u x c and the moment
/// about the centroid m_c = m - c x n, the law n = K_se (v_c - v*), m_c = K_bt (u - u*) is work-conjugate
/// and exact for an offset centroid; it is what makes the cable's lever arm r + ybar in a cut portion.
struct SectionLaw {
  Vec3 shear_extension_compliance = Vec3::Zero();  ///< (1/GA, 1/GA, 1/EA); 0 = rigid (inextensible)
  Vec3 bending_stiffness = Vec3::Zero();           ///< (EI_xx, EI_yy, GJ) at the centroid, linear part
  Vec3 centroid = Vec3::Zero();                    ///< c in the body frame (z = 0)
  Vec3 rest_curvature = Vec3::Zero();              ///< u*
  /// Superelastic bending about y per branch; null = linear with bending_stiffness.y().
  std::shared_ptr<const MomentCurvatureTable> bending_loading, bending_unloading;

  /// Strains (v, u) from the internal force and moment in the body frame.
  template <typename T>
  void strains(const Vec3T<T>& n, const Vec3T<T>& m, Branch branch, Vec3T<T>& v, Vec3T<T>& u) const {
    // A centred section (c = 0: tubes, uncut links) and an inextensible, unshearable one (compliance 0)
    // skip the terms that vanish (the same values).
    const bool centred = centroid.isZero();
    const Vec3T<T> c = centroid.cast<T>();
    const Vec3T<T> mc = centred ? m : Vec3T<T>(m - cross3(c, n));
    Vec3T<T> du;
    du.x() = mc.x() / bending_stiffness.x();
    const auto& table = branch == Branch::Loading ? bending_loading : bending_unloading;
    du.y() = table ? table->curvature(mc.y()) : mc.y() / bending_stiffness.y();
    du.z() = mc.z() / bending_stiffness.z();
    u = rest_curvature.cast<T>() + du;
    v = Vec3T<T>(T(0), T(0), T(1));
    if (!shear_extension_compliance.isZero()) v += shear_extension_compliance.cast<T>().cwiseProduct(n);
    if (!centred) v -= cross3(du, c);
  }

  /// Whether a wrench in the body x-z plane, (n_x, 0, n_z) and (0, m_y, 0), gives strains in it: a centroid
  /// and a rest curvature that do not leave the plane.
  bool keepsPlane() const {
    return centroid.y() == 0.0 && centroid.z() == 0.0 && rest_curvature.x() == 0.0 && rest_curvature.z() == 0.0;
  }
  /// strains() of such a wrench (keepsPlane()): v = (v_x, 0, v_z), u = (0, u_y, 0). The operations on the
  /// components that are not zero are those of strains(), in its order, so the values are the same to the
  /// bit; the terms that are exactly zero are skipped.
  template <typename T>
  void planarStrains(const T& nx, const T& nz, const T& my, Branch branch, T& vx, T& vz, T& uy) const {
    const bool centred = centroid.isZero();
    const T mcy = centred ? my : T(my - (T(centroid.z()) * nx - T(centroid.x()) * nz));
    const auto& table = branch == Branch::Loading ? bending_loading : bending_unloading;
    const T duy = table ? table->curvature(mcy) : T(mcy / bending_stiffness.y());
    uy = T(rest_curvature.y()) + duy;
    vx = T(0);
    vz = T(1);
    if (!shear_extension_compliance.isZero()) {
      vx += T(shear_extension_compliance.x()) * nx;
      vz += T(shear_extension_compliance.z()) * nz;
    }
    if (!centred) vz -= T(0) * T(centroid.y()) - duy * T(centroid.x());
  }
};

}  // namespace contactrod
