// One-pass regressors of a chain of single-DOF joints whose motion subspace S is constant in the child's frame
// (revolute, prismatic, helical, their unaligned and unbounded forms): the regressors the laws and the learner
// otherwise build from several computeJointTorqueRegressor calls, from one forward kinematics and one sweep.
//
// - slotine(q, q̇, w, a): Y with Y θ = D(q) a + C(q, q̇) w + g(q), C the Christoffel one: RNEA's quadratic term
//   polarized in (q̇, w) body by body, the same bilinear form as ¼[Y(q, q̇ + w, 0) − Y(q, q̇ − w, 0)] + Y(q, 0, a)
//   (slotine_li.py's three calls), in one sweep; w = q̇ gives computeJointTorqueRegressor(q, q̇, a).
// - momentum(q, q̇): Y_p (D(q) q̇ = Y_p θ) and Y_ℓ (ℓ = Ḋ q̇ − C q̇ − g = Y_ℓ θ) exactly: p_j = S_jᵀ Σ h_i over the
//   bodies i the joint j carries, so ṗ_j − τ_j = (v_j × S_j)ᵀ Σ h_i − g_j (the momentum's Newton–Euler terms cancel
//   with τ's). momentum.py takes Ḋ q̇ by a central difference (its error about 1e-11 of the regressor).
//
// Rows pair each joint's S (world frame) with each body's regressor (world frame, 6 × 10); the body regressor is
// Pinocchio's bodyRegressor (regressor.hxx, BSD-2-Clause), written out here so that regressor.hpp, whose
// computeJointTorqueRegressor is inline, is not compiled again (core.cpp says why).
#pragma once

#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>

#include <vector>

namespace passes {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Body = Eigen::Matrix<double, 6, 10>;
using Model = pinocchio::Model;
using Data = pinocchio::Data;

inline Eigen::Matrix3d skew(const Eigen::Vector3d& x) {
  Eigen::Matrix3d s;
  s << 0.0, -x[2], x[1], x[2], 0.0, -x[0], -x[1], x[0], 0.0;
  return s;
}

// f = I a + v ×* I v = R π (π = m, m c, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz), motions as (linear, angular)
inline void body_regressor(const Vec6& v, const Vec6& a, Body& res) {
  const Eigen::Vector3d w = v.tail<3>(), aa = a.tail<3>();
  const Eigen::Vector3d acc = a.head<3>() + w.cross(v.head<3>());
  res.setZero();
  res.block<3, 1>(0, 0) = acc;
  res.block<3, 3>(0, 1) = w * w.transpose() - w.squaredNorm() * Eigen::Matrix3d::Identity() + skew(aa);
  res.block<3, 3>(3, 1) = skew(-acc);
  const double x = w[0], y = w[1], z = w[2];
  Eigen::Matrix<double, 3, 6> c;  // ω × (I ω) and I a: bigL of regressor.hxx
  c << 0.0, -z * x, -z * y, y * x, y * y - z * z, z * y,
       z * x, z * y, 0.0, z * z - x * x, -y * x, -z * x,
       -y * x, x * x - y * y, y * x, -z * y, z * x, 0.0;
  c(0, 0) += aa[0]; c(0, 1) += aa[1]; c(0, 3) += aa[2];
  c(1, 1) += aa[0]; c(1, 2) += aa[1]; c(1, 4) += aa[2];
  c(2, 3) += aa[0]; c(2, 4) += aa[1]; c(2, 5) += aa[2];
  res.block<3, 6>(3, 4) = c;
}

inline Vec6 cross(const Vec6& a, const Vec6& b) {  // motion × motion
  Vec6 out;
  out.head<3>() = a.tail<3>().cross(b.head<3>()) + a.head<3>().cross(b.tail<3>());
  out.tail<3>() = a.tail<3>().cross(b.tail<3>());
  return out;
}

inline Vec6 act_inv(const pinocchio::SE3& m, const Vec6& v) {  // motion from the parent's frame into the child's
  Vec6 out;
  out.head<3>() = m.rotation().transpose() * (v.head<3>() - m.translation().cross(v.tail<3>()));
  out.tail<3>() = m.rotation().transpose() * v.tail<3>();
  return out;
}

inline Vec6 act(const pinocchio::SE3& m, const Vec6& v) {  // motion into the frame m is expressed in
  Vec6 out;
  out.tail<3>() = m.rotation() * v.tail<3>();
  out.head<3>() = m.rotation() * v.head<3>() + m.translation().cross(out.tail<3>());
  return out;
}

inline void act_forces(const pinocchio::SE3& m, const Body& in, Body& out) {  // 10 forces into m's frame
  out.topRows<3>().noalias() = m.rotation() * in.topRows<3>();
  out.bottomRows<3>().noalias() = m.rotation() * in.bottomRows<3>();
  out.bottomRows<3>().noalias() += skew(m.translation()) * out.topRows<3>();
}

class Passes {
 public:
  // S of each joint at configurations q0 and q1 (forward kinematics at unit rates); usable when every joint has
  // one DOF and the same S at both
  bool prepare(const Model& model, Data& data, const Eigen::VectorXd& q0, const Eigen::VectorXd& q1) {
    ready_ = false;
    const int nj = model.njoints;
    if (model.nv != nj - 1 || q0.size() != model.nq || q1.size() != model.nq) return false;
    axis_.assign(nj, Vec6::Zero());
    parent_.assign(model.parents.begin(), model.parents.end());
    col_.assign(nj, 0);
    for (int i = 1; i < nj; ++i) {
      if (model.joints[i].nv() != 1) return false;
      col_[i] = model.joints[i].idx_v();
    }
    Eigen::VectorXd e = Eigen::VectorXd::Zero(model.nv);
    for (int i = 1; i < nj; ++i) {
      e.setZero();
      e[col_[i]] = 1.0;
      pinocchio::forwardKinematics(model, data, Eigen::Ref<const Eigen::VectorXd>(q0),
                                   Eigen::Ref<const Eigen::VectorXd>(e));
      axis_[i] = data.v[i].toVector();
      pinocchio::forwardKinematics(model, data, Eigen::Ref<const Eigen::VectorXd>(q1),
                                   Eigen::Ref<const Eigen::VectorXd>(e));
      if ((data.v[i].toVector() - axis_[i]).lpNorm<Eigen::Infinity>() > 1e-12 * (1.0 + axis_[i].norm())) return false;
    }
    v_.assign(nj, Vec6::Zero());
    w_ = a_ = s0_ = u0_ = v_;
    body_.assign(nj, Body::Zero());
    grav_ = body_;
    ready_ = true;
    return true;
  }

  bool ready() const { return ready_; }

  // Y [n × 10 nb] with Y θ = D(q) a + C(q, q̇) w + g(q)
  template <typename Out>
  void slotine(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& v, const Eigen::Ref<const Eigen::VectorXd>& w,
               const Eigen::Ref<const Eigen::VectorXd>& a, Out&& out) {
    pinocchio::forwardKinematics(model, data, q);
    const int nj = model.njoints;
    Vec6 minus_g;
    minus_g << -model.gravity.linear(), -model.gravity.angular();
    Body r1, r2;
    for (int i = 1; i < nj; ++i) {
      const int lam = parent_[i], k = col_[i];
      const auto& x = data.liMi[i];
      const Vec6 vj = axis_[i] * v[k], wj = axis_[i] * w[k];
      v_[i] = vj;
      w_[i] = wj;
      if (lam > 0) {
        v_[i] += act_inv(x, v_[lam]);
        w_[i] += act_inv(x, w_[lam]);
      }
      a_[i] = act_inv(x, lam > 0 ? a_[lam] : minus_g) + axis_[i] * a[k] + 0.5 * (cross(v_[i], wj) + cross(w_[i], vj));
      body_regressor(0.5 * (v_[i] + w_[i]), a_[i], r1);
      body_regressor(0.5 * (v_[i] - w_[i]), Vec6::Zero(), r2);
      r1 -= r2;
      act_forces(data.oMi[i], r1, body_[i]);
      s0_[i] = act(data.oMi[i], axis_[i]);
    }
    out.setZero();
    for (int i = 1; i < nj; ++i)
      for (int j = i; j > 0; j = parent_[j]) out.row(col_[j]).segment(10 * (i - 1), 10).noalias() = s0_[j].transpose() * body_[i];
  }

  // Y_p and Y_ℓ [n × 10 nb each]: D(q) q̇ = Y_p θ and Ḋ q̇ − C(q, q̇) q̇ − g(q) = Y_ℓ θ (the bodies' parameters only)
  template <typename Out>
  void momentum(const Model& model, Data& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                const Eigen::Ref<const Eigen::VectorXd>& v, Out&& mom, Out&& rest) {
    pinocchio::forwardKinematics(model, data, q);
    const int nj = model.njoints;
    Vec6 minus_g;
    minus_g << -model.gravity.linear(), -model.gravity.angular();
    Body r;
    for (int i = 1; i < nj; ++i) {
      const int lam = parent_[i];
      const auto& x = data.liMi[i];
      v_[i] = axis_[i] * v[col_[i]];
      if (lam > 0) v_[i] += act_inv(x, v_[lam]);
      a_[i] = act_inv(x, lam > 0 ? a_[lam] : minus_g);  // the gravity field in the body's frame
      body_regressor(Vec6::Zero(), v_[i], r);  // h = I v
      act_forces(data.oMi[i], r, body_[i]);
      body_regressor(Vec6::Zero(), a_[i], r);  // I (−g)
      act_forces(data.oMi[i], r, grav_[i]);
      s0_[i] = act(data.oMi[i], axis_[i]);
      u0_[i] = cross(act(data.oMi[i], v_[i]), s0_[i]);  // Ṡ_j in the world frame
    }
    mom.setZero();
    rest.setZero();
    for (int i = 1; i < nj; ++i)
      for (int j = i; j > 0; j = parent_[j]) {
        auto m = mom.row(col_[j]).segment(10 * (i - 1), 10);
        auto l = rest.row(col_[j]).segment(10 * (i - 1), 10);
        m.noalias() = s0_[j].transpose() * body_[i];
        l.noalias() = u0_[j].transpose() * body_[i];
        l.noalias() -= s0_[j].transpose() * grav_[i];
      }
  }

 private:
  bool ready_ = false;
  std::vector<Vec6> axis_, v_, w_, a_, s0_, u0_;
  std::vector<int> parent_, col_;
  std::vector<Body> body_, grav_;
};

}  // namespace passes
