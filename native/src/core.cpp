// The compiled core of piecewise_adaptive: the adaptive laws' step and the sampled loop's plant, in C++
// against the headers and libraries the `pin` wheel ships. Same maths, same order of operations as the
// pure-Python path (piecewise_adaptive.controllers), which stays the reference: tests compare both.
//
// Every function here is a kernel: it reads its inputs, writes its outputs and returns whether it
// succeeded. It raises nothing about the user's input: on a failure (a non-finite value, D̂ not
// positive definite, an estimate leaving the consistent set) it returns false, writes nothing the
// caller keeps, and the caller re-runs the step in Python, which raises our error with its message.
#include <boost/python.hpp>
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include "passes.hpp"
#include "pseudo.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <tuple>
#include <limits>
#include <vector>

namespace nb = nanobind;
namespace bp = boost::python;
using Model = pinocchio::Model;
using Data = pinocchio::Data;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using CVecRef = Eigen::Ref<const Vec>;
using VecRef = Eigen::Ref<Vec>;
using CRowRef = Eigen::Ref<const RowMat>;
using RowRef = Eigen::Ref<RowMat>;
using IndexRef = Eigen::Ref<Eigen::Matrix<int64_t, Eigen::Dynamic, 1>>;

// Pinocchio's algorithms, compiled once in its library (libpinocchio_default, at exactly these argument types) and
// not again here: aba, crba and rnea's kernel are declared extern (their explicit instantiations), and the
// regressor, which regressor.hpp defines inline (so GCC would compile it again despite an extern declaration), is
// declared without its definition. Calls reach them only through the wrappers below, qualified (::aba), so that
// argument-dependent lookup does not pick Pinocchio's templates at other argument types. Compiling them here was
// most of the build's three minutes.
namespace pinocchio {
namespace impl {
extern template const Data::TangentVectorType& rnea<double, 0, JointCollectionDefaultTpl, CVecRef, CVecRef, CVecRef>(
    const Model&, Data&, const Eigen::MatrixBase<CVecRef>&, const Eigen::MatrixBase<CVecRef>&,
    const Eigen::MatrixBase<CVecRef>&);
}  // namespace impl
extern template const Data::TangentVectorType& aba<double, 0, JointCollectionDefaultTpl, CVecRef, CVecRef, CVecRef>(
    const Model&, Data&, const Eigen::MatrixBase<CVecRef>&, const Eigen::MatrixBase<CVecRef>&,
    const Eigen::MatrixBase<CVecRef>&, Convention);
extern template const Data::MatrixXs& crba<double, 0, JointCollectionDefaultTpl, CVecRef>(
    const Model&, Data&, const Eigen::MatrixBase<CVecRef>&, Convention);
template <typename Scalar, int Options, template <typename, int> class JointCollectionTpl, typename ConfigVectorType,
          typename TangentVectorType1, typename TangentVectorType2>
typename DataTpl<Scalar, Options, JointCollectionTpl>::MatrixXs& computeJointTorqueRegressor(
    const ModelTpl<Scalar, Options, JointCollectionTpl>& model, DataTpl<Scalar, Options, JointCollectionTpl>& data,
    const Eigen::MatrixBase<ConfigVectorType>& q, const Eigen::MatrixBase<TangentVectorType1>& v,
    const Eigen::MatrixBase<TangentVectorType2>& a);
}  // namespace pinocchio

namespace {

// a body is physically consistent when J − δ|tr J|·1 is positive definite: consistency.CONSISTENCY_FLOOR (64 ε)
constexpr double kConsistencyFloor = 64.0 * std::numeric_limits<double>::epsilon();

// a copy of the C++ model behind a Python pinocchio.Model (Pinocchio's own boost.python binding)
Model model_of(nb::handle handle) {
  bp::object object{bp::handle<>(bp::borrowed(handle.ptr()))};
  bp::extract<Model&> model(object);
  if (!model.check()) throw nb::type_error("expected a pinocchio.Model");
  return model();
}

bool finite(const Eigen::Ref<const Vec>& x) { return x.allFinite(); }

double sign(double x) { return (x > 0.0) - (x < 0.0); }

// Pinocchio's algorithms at exactly the argument types its library instantiates (declared above)
const Vec& rnea(const Model& m, Data& d, CVecRef q, CVecRef v, CVecRef a) { return pinocchio::rnea(m, d, q, v, a); }
const Vec& aba(const Model& m, Data& d, CVecRef q, CVecRef v, CVecRef tau) { return pinocchio::aba(m, d, q, v, tau); }
void crba(const Model& m, Data& d, CVecRef q) { pinocchio::crba(m, d, q); }
const Data::MatrixXs& regressor(const Model& m, Data& d, const Vec& q, const Vec& v, const Vec& a) {
  return pinocchio::computeJointTorqueRegressor(m, d, q, v, a);
}

}  // namespace

// The plant: ABA of each mode's model with its joint friction; RK4 under a torque held over a period (the
// sampled loop), or one evaluation inside the continuous loop's right-hand side.
class Plant {
 public:
  Plant(nb::list models, std::vector<Vec> viscous, std::vector<Vec> coulomb)
      : viscous_(std::move(viscous)), coulomb_(std::move(coulomb)) {
    for (auto m : models) models_.push_back(model_of(m));
    for (const auto& m : models_) datas_.emplace_back(m);
    for (size_t i = 0; i < models_.size(); ++i)
      friction_.push_back(viscous_[i].cwiseAbs().sum() > 0.0 || coulomb_[i].cwiseAbs().sum() > 0.0);
    if (models_.empty() || viscous_.size() != models_.size() || coulomb_.size() != models_.size())
      throw nb::value_error("one model, viscous and Coulomb vector per mode");
    n_ = models_.front().nv;
    const int n = n_;
    f_ = a1_ = a2_ = a3_ = a4_ = v2_ = v3_ = v4_ = x_ = Vec::Zero(n);
  }

  // q̈ [rad/s²] of ``mode``'s plant
  bool accel(int mode, CVecRef q, CVecRef v, CVecRef tau, VecRef out) {
    if (!sized(mode, q, v, tau) || out.size() != n_) return false;
    out = aba(mode, q, v, tau);
    return true;
  }

  // ``steps`` classical RK4 steps of length h [s] of (q, q̇), in place
  bool rk4(int mode, VecRef q, VecRef v, CVecRef tau, double h, int steps) {
    if (!sized(mode, q, v, tau)) return false;
    const double half = 0.5 * h, sixth = h / 6.0;
    for (int k = 0; k < steps; ++k) {
      a1_ = aba(mode, q, v, tau);
      v2_ = v + half * a1_;
      x_ = q + half * v;
      a2_ = aba(mode, x_, v2_, tau);
      v3_ = v + half * a2_;
      x_ = q + half * v2_;
      a3_ = aba(mode, x_, v3_, tau);
      v4_ = v + h * a3_;
      x_ = q + h * v3_;
      a4_ = aba(mode, x_, v4_, tau);
      q += sixth * (v + 2.0 * (v2_ + v3_) + v4_);
      v += sixth * (a1_ + 2.0 * (a2_ + a3_) + a4_);
    }
    return true;
  }

  bool sized(int mode, CVecRef q, CVecRef v, CVecRef tau) const {
    return mode >= 0 && mode < static_cast<int>(models_.size()) && q.size() == n_ && v.size() == n_ &&
           tau.size() == n_;
  }

  const Vec& aba(int mode, CVecRef q, CVecRef v, CVecRef tau) {
    if (friction_[mode]) {
      f_ = tau - viscous_[mode].cwiseProduct(v);
      for (int j = 0; j < f_.size(); ++j) f_[j] -= coulomb_[mode][j] * sign(v[j]);
      return ::aba(models_[mode], datas_[mode], q, v, f_);
    }
    return ::aba(models_[mode], datas_[mode], q, v, tau);
  }

 private:

  std::vector<Model> models_;
  std::vector<Data> datas_;
  std::vector<Vec> viscous_, coulomb_;
  std::vector<bool> friction_;
  int n_ = 0;
  Vec f_, a1_, a2_, a3_, a4_, v2_, v3_, v4_, x_;
};

// The law of one robot: computed torque (eq. 5.35) or Slotine–Li (eq. 4.36) over a bank of slots.
class Law {
 public:
  Law(nb::handle regressor_model, nb::handle estimate_model, int kind, int n_bodies, int viscous, int coulomb,
      std::vector<Vec> k0, std::vector<Vec> k1, std::vector<RowMat> btp_q, std::vector<RowMat> btp_v,
      std::vector<RowMat> lam, std::vector<RowMat> kd, RowMat gamma, RowMat body_gain, bool logdet, double sigma,
      double dead_zone, Vec lower, Vec upper, RowMat e_t, RowMat f_t, RowMat e_pinv_t, double singular_ratio)
      : model_(model_of(regressor_model)), data_(model_), est_(model_of(estimate_model)), est_data_(est_),
        kind_(kind), nb_(n_bodies), viscous_(viscous), coulomb_(coulomb), k0_(std::move(k0)), k1_(std::move(k1)),
        btp_q_(std::move(btp_q)), btp_v_(std::move(btp_v)), lam_(std::move(lam)), kd_(std::move(kd)),
        gamma_(std::move(gamma)), body_gain_(std::move(body_gain)), logdet_(logdet), sigma_(sigma),
        dead_zone_(dead_zone), lower_(std::move(lower)), upper_(std::move(upper)), maps_(e_t, f_t, e_pinv_t),
        singular_ratio_(singular_ratio) {
    if (!maps_.sized()) throw std::invalid_argument("Law: the pseudo-inertia maps must be 10 x 16, 10 x 16, 16 x 10");
    n_ = model_.nv;
    p_ = static_cast<int>(gamma_.cols());
    for (std::size_t m = 0; m < k0_.size(); ++m)  // ModeGains.slow: the slower root's real part of s² + K1 s + K0
      slow_.push_back(k1_[m] / 2.0 - (k1_[m].array().square() / 4.0 - k0_[m].array()).max(0.0).sqrt().matrix());
    gravity_ = est_.gravity;
    for (int k = 0; k < p_; ++k)
      if (std::isfinite(lower_[k]) || std::isfinite(upper_[k])) bounded_.push_back(k);
    block_ = RowMat::Zero(n_, 10 * nb_);
    tmp_ = RowMat::Zero(n_, 10 * nb_);
    zero_ = Vec::Zero(n_);
    gradient_ = dz_ = Vec::Zero(p_);
    accel_ = Vec::Zero(n_);
    q_ = v_ = w_a_ = va_ = vb_ = v_r_ = a_r_ = s_ = a_q_ = r_ = y_ = Vec::Zero(n_);
  }

  // tr(Φ Γ Φᵀ) of slot ``slot``'s metric at θ̂ (Learner.observe's, BankLaw.directions of Φ's rows summed against
  // Φ); NaN on a size or a slot it cannot take
  double metric_trace(CVecRef theta, int slot, CRowRef phi) const {
    if (theta.size() != p_ || phi.rows() != n_ || phi.cols() != p_ || slot < 0 || slot >= gamma_.rows())
      return std::numeric_limits<double>::quiet_NaN();
    return trace_metric(theta, slot, phi);
  }

  // the one-pass regressors (passes.hpp) at configurations q0, q1 where the model qualifies; whether it does
  bool use_passes(const Vec& q0, const Vec& q1) { return passes_.prepare(model_, data_, q0, q1); }

  int n() const { return n_; }
  int p() const { return p_; }

  // u [N·m] of ``mode`` at (q, q̇) with the desired state, θ̂ = z[:p]; false if not finite
  bool torque(int mode, CVecRef q, CVecRef v, CVecRef qd, CVecRef vd, CVecRef ad, CVecRef z, long key,
              VecRef tau) {
    if (!sized(mode, q, v, qd, vd, ad, z) || tau.size() != n_) return false;
    if (kind_ == 0) {
      a_q_ = ad - k1_[mode].cwiseProduct(v - vd) - k0_[mode].cwiseProduct(q - qd);
      load(z);
      tau = ::rnea(est_, est_data_, q, v, a_q_);
      if (viscous_ >= 0) {
        reference_velocity(mode, q, qd, vd);  // friction at q̇_r (ModeGains.reference_velocity)
        for (int j = 0; j < n_; ++j) tau[j] += z[viscous_ + j] * v_r_[j] + z[coulomb_ + j] * sign(v_r_[j]);
      }
    } else {
      regress(mode, q, v, qd, vd, ad, key);
      tau.noalias() = block_ * z.head(10 * nb_);
      tau += z.segment(10 * nb_, n_).cwiseProduct(a_r_);
      tau.noalias() -= kd_[mode] * s_;
      if (viscous_ >= 0)
        for (int j = 0; j < n_; ++j) tau[j] += z[viscous_ + j] * v_r_[j] + z[coulomb_ + j] * sign(v_r_[j]);
    }
    return finite(tau);
  }

  // ż = θ̂̇ of slot ``slot`` (the law's gradient, then Γ or the log-det metric, σ, dead zone, bounds);
  // ``a`` is the measured q̈ (computed torque only); ``ref`` the σ-modification's target
  bool rate(int mode, int slot, CVecRef q, CVecRef v, CVecRef a, CVecRef qd, CVecRef vd, CVecRef ad, CVecRef z,
            CVecRef ref, bool adapting, long key, VecRef dz) {
    if (!sized(mode, q, v, qd, vd, ad, z) || a.size() != n_ || ref.size() != p_ || dz.size() != p_ || slot < 0 ||
        slot >= gamma_.rows())
      return false;
    const int inertial = 10 * nb_;
    if (kind_ == 0) {
      r_.noalias() = btp_q_[mode] * (q - qd);
      r_.noalias() += btp_v_[mode] * (v - vd);
      if (!inverse_inertia(q, z)) return false;
      q_ = q;
      v_ = v;
      w_a_ = a;
      const auto& w = ::regressor(model_, data_, q_, v_, w_a_);
      gradient_.head(inertial).noalias() = w.transpose() * y_;
      diagonal_gradient(a, v, v, y_);  // the plant's regressor: Coulomb sign q̇ (state_derivative says why)
    } else {
      regress(mode, q, v, qd, vd, ad, key);
      gradient_.head(inertial).noalias() = block_.transpose() * s_;
      diagonal_gradient(a_r_, v_r_, v_r_, s_);
    }
    if (learn_ != nullptr) add_learning(z);
    const double error_norm = dead_zone_ > 0.0 ? (q - qd).norm() : std::numeric_limits<double>::infinity();
    if (error_norm < dead_zone_ || !adapting) {
      dz.setZero();
    } else {
      dz = -gamma_.row(slot).transpose().cwiseProduct(gradient_);
      if (logdet_) natural(z, slot, dz);
    }
    if (sigma_ > 0.0) dz -= sigma_ * (z.head(p_) - ref);
    for (int k : bounded_)
      if ((z[k] <= lower_[k] && dz[k] < 0.0) || (z[k] >= upper_[k] && dz[k] > 0.0)) dz[k] = 0.0;
    return finite(dz);
  }

  // the bounds enforced on z, then whether every body is physically consistent (log-det) and z finite
  bool post_step(VecRef z) const {
    if (z.size() != p_) return false;
    for (int k : bounded_) z[k] = std::min(std::max(z[k], lower_[k]), upper_[k]);
    if (!finite(z)) return false;
    return !logdet_ || consistent(z);
  }

  bool consistent(CVecRef z) const {
    if (z.size() < 10 * nb_) return false;
    for (int b = 0; b < nb_; ++b) {
      pseudo::Mat4 j = maps_.pseudo_inertia(z.segment<10>(10 * b));
      j.diagonal().array() -= kConsistencyFloor * std::abs(j.trace());  // consistency.CONSISTENCY_FLOOR's rule
      Eigen::LLT<pseudo::Mat4> llt(j);
      if (llt.info() != Eigen::Success) return false;
    }
    return true;
  }

  // One step of the realtime loop in a told mode, no switch: torque, clip, Euler update of the slot. ``h`` [s]: the
  // time since the last fresh sample (v_prev, q_prev), the finite difference's; ``h_euler`` [s]: the update's step
  // (RealtimeController: h capped at LATE typical periods). A sample whose q and v equal the last fresh one exactly
  // is repeated (stale): it only controls. Returns -1 on any failure (nothing written that the caller keeps: an
  // update that would leave the consistent set is Python's to shorten or refuse), else saturated | adapted << 1 |
  // repeated << 2. ``adapting``: false while a detecting law distrusts the mode in use (θ̂̇ = 0 but for σ).
  int step(int mode, int slot, double h, double h_euler, CVecRef q, CVecRef v, bool measured, CVecRef a_meas,
           CVecRef v_prev, CVecRef q_prev, CVecRef qd, CVecRef vd, CVecRef ad, CVecRef z, CVecRef ref, CVecRef limit,
           bool limited, bool may_adapt, bool adapting, VecRef tau, VecRef z_out) {
    if (a_meas.size() != n_ || v_prev.size() != n_ || q_prev.size() != n_ || limit.size() != n_ ||
        z_out.size() != p_ || !(h > 0.0) || !(h_euler > 0.0))
      return -1;
    if (!finite(q) || !finite(v) || !finite(qd) || !finite(vd) || !finite(ad) || (measured && !finite(a_meas)))
      return -1;
    ++key_;
    if (!torque(mode, q, v, qd, vd, ad, z, key_, tau)) return -1;
    bool saturated = false;
    if (limited)
      for (int j = 0; j < n_; ++j)
        if (std::abs(tau[j]) > limit[j]) saturated = true;
    if (saturated) tau = tau.cwiseMax(-limit).cwiseMin(limit);
    const bool repeated = (q.array() == q_prev.array()).all() && (v.array() == v_prev.array()).all();
    if (saturated || repeated || !may_adapt) return (saturated ? 1 : 0) | (repeated ? 4 : 0);
    if (measured) {
      accel_ = a_meas;
    } else {
      accel_ = (v - v_prev) / h;
    }
    if (!rate(mode, slot, q, v, accel_, qd, vd, ad, z, ref, adapting, key_, dz_)) return -1;
    z_out = z + h_euler * dz_;
    if (!post_step(z_out)) return -1;
    return (saturated ? 1 : 0) | 2;
  }

  // (Y_p, Y_ℓ) of controllers.momentum.MomentumRegressor at (q, q̇) into ``out`` [2n × p] (detection's momentum
  // balance of every mode, where no learner step computes them); false on a size or a value it cannot take
  bool momentum_pieces(CVecRef q, CVecRef v, RowRef out) {
    if (q.size() != model_.nq || v.size() != n_ || out.rows() != 2 * n_ || out.cols() != p_ || !finite(q) ||
        !finite(v))
      return false;
    if (!pieces_ready_) prepare_pieces();
    pieces(q, v);
    out.topRows(n_) = mom_;
    out.bottomRows(n_) = rest_;
    return true;
  }

  // controllers.momentum.MomentumRegressor.inertias: every mode's D_i(q) [k × n·n, row-major] from the estimates
  // ``est`` [k × p] (CRBA on a scratch copy of the estimate model, armature included; the detector's inertias,
  // change_test.carried); false on a size or a value it cannot take
  bool mode_inertias(CVecRef q, CRowRef est, RowRef out) {
    if (q.size() != est_.nq || est.cols() != p_ || out.rows() != est.rows() || out.cols() != n_ * n_ || !finite(q) ||
        !est.allFinite())
      return false;
    if (!scratch_ready_) {
      scratch_ = est_;
      scratch_data_ = Data(scratch_);
      scratch_ready_ = true;
    }
    for (Eigen::Index i = 0; i < est.rows(); ++i) {
      for (int b = 0; b < nb_; ++b) {
        const Eigen::Matrix<double, 10, 1> pi = est.row(i).segment<10>(10 * b).transpose();
        scratch_.inertias[b + 1] = pinocchio::Inertia::FromDynamicParameters(pi);
      }
      scratch_.armature = est.row(i).segment(10 * nb_, n_).transpose();
      ::crba(scratch_, scratch_data_, q);
      const Mat& m = scratch_data_.M;  // (its upper triangle)
      for (int r = 0; r < n_; ++r)
        for (int c = 0; c < n_; ++c) out(i, r * n_ + c) = r <= c ? m(r, c) : m(c, r);
    }
    return true;
  }

  // Composite and concurrent learning (controllers.learning.Learner, controllers.torque_filter.TorqueFilter):
  // the filter's bandwidth a [1/s], the prediction rate κ [1/s] and the filter's order (1 or 2). The free model
  // (gravity off) gives D(q) q̇'s regressor.
  void set_learning(double bandwidth, double rate, int order, double stick_speed) {
    bandwidth_ = bandwidth;
    rate_ = rate;
    order_ = order;
    stick_speed_ = stick_speed;
    prepare_pieces();
    tail_rate_ = eps_ = Vec::Zero(n_);
    stack_ = Vec::Zero(p_);
    learning_ = true;
  }

  // One step of the realtime loop in a told mode with the learner (RealtimeController._step_python's order): the
  // filter absorbs the time h since the last fresh sample, the torque going from tau0 to tau1 [N·m] over it. Its
  // state comes in packed as it goes out (TorqueFilter.packed): ``state`` [at least 6n × p] the sections p1, p2, l1,
  // l2 and the last inputs mom0, rest0 [n × p each], ``state_vectors`` [6n] the sections t1, t2, (y,) the stick
  // indicator's g1, g2 and the last sample's q̇ (kept as it came where the filter does not watch for sticking); the
  // new ones, then Φ, go into ``filter_out`` [7n × p], t1, t2, y, g1, g2 and q̇ into ``vector_out`` [6n]. Then the
  // composite gain ρ from tr(Φ Γ Φᵀ) and ``peak``; then torque, clip and the Euler update with ρ Φᵀε + ρ_c (A θ̂ − b)
  // added to the gradient, z's tail (the filter's torque sections a continuous loop carries) moved by a(τ − H¹τ,
  // H¹τ − H²τ). A stack offer or reload is not done here: the caller runs those steps in Python. Returns (code as
  // step's, ρ, the new peak).
  std::tuple<int, double, double> learn_step(
      int mode, int slot, double h, double h_euler, CVecRef q, CVecRef v, bool measured, CVecRef a_meas,
      CVecRef v_prev, CVecRef q_prev, CVecRef qd, CVecRef vd, CVecRef ad, CVecRef z, CVecRef ref, CVecRef limit,
      bool limited, bool may_adapt, bool adapting, CVecRef tau0, CVecRef tau1, CRowRef state, CVecRef state_vectors,
      double peak, CRowRef a_matrix, CVecRef b_vector, double rho_c, RowRef filter_out, VecRef vector_out, VecRef tau,
      VecRef z_out) {
    const std::tuple<int, double, double> failed{-1, 0.0, peak};
    const int tail = static_cast<int>(z.size()) - p_;
    if (!learning_ || tail < 0 || (tail != 0 && tail != order_ * n_) || z_out.size() != z.size() ||
        tau.size() != n_ || tau0.size() != n_ || tau1.size() != n_ || state.rows() < 6 * n_ || state.cols() != p_ ||
        state_vectors.size() != 6 * n_ || vector_out.size() != 6 * n_ || filter_out.rows() != 7 * n_ ||
        filter_out.cols() != p_)
      return failed;
    const auto p1 = state.middleRows(0, n_), p2 = state.middleRows(n_, n_), l1 = state.middleRows(2 * n_, n_),
               l2 = state.middleRows(3 * n_, n_), mom0 = state.middleRows(4 * n_, n_),
               rest0 = state.middleRows(5 * n_, n_);
    const auto t1 = state_vectors.segment(0, n_), t2 = state_vectors.segment(n_, n_),
               g1 = state_vectors.segment(3 * n_, n_), g2 = state_vectors.segment(4 * n_, n_),
               v0 = state_vectors.segment(5 * n_, n_);
    if (rho_c > 0.0 && (a_matrix.rows() != p_ || a_matrix.cols() != p_ || b_vector.size() != p_)) return failed;
    if (a_meas.size() != n_ || v_prev.size() != n_ || q_prev.size() != n_ || limit.size() != n_ || !(h > 0.0) ||
        !(h_euler > 0.0) || mode < 0 || mode >= static_cast<int>(kind_ == 0 ? k0_.size() : lam_.size()) ||
        q.size() != n_ || v.size() != n_ || qd.size() != n_ || vd.size() != n_ || ad.size() != n_)
      return failed;
    if (!finite(q) || !finite(v) || !finite(qd) || !finite(vd) || !finite(ad) || !finite(tau0) || !finite(tau1) ||
        (measured && !finite(a_meas)))
      return failed;
    const auto theta = z.head(p_);
    ++key_;
    if (!torque(mode, q, v, qd, vd, ad, theta, key_, tau)) return failed;
    bool saturated = false;
    if (limited)
      for (int j = 0; j < n_; ++j)
        if (std::abs(tau[j]) > limit[j]) saturated = true;
    const bool repeated = (q.array() == q_prev.array()).all() && (v.array() == v_prev.array()).all();
    if (repeated) {  // only controls: the filter does not see a repeated sample
      if (saturated) tau = tau.cwiseMax(-limit).cwiseMin(limit);
      return {(saturated ? 1 : 0) | 4, 0.0, peak};
    }
    tail_rate_ = tau;  // z's tail follows the law's own (unclipped) torque, as BankLaw._tau
    if (saturated) tau = tau.cwiseMax(-limit).cwiseMin(limit);
    // the filter (TorqueFilter.step), in its order of operations
    pieces(q, v);
    const double keep = std::exp(-bandwidth_ * h);
    const double c = -std::expm1(-bandwidth_ * h) / (bandwidth_ * h);
    const double now = 1.0 - c, before = c - keep;
    auto p1_new = filter_out.middleRows(0, n_), p2_new = filter_out.middleRows(n_, n_);
    auto l1_new = filter_out.middleRows(2 * n_, n_), l2_new = filter_out.middleRows(3 * n_, n_);
    auto phi = filter_out.middleRows(6 * n_, n_);
    p1_new = keep * p1 + now * mom_ + before * mom0;
    l1_new = keep * l1 + now * rest_ + before * rest0;
    p2_new = keep * p2 + now * p1_new + before * p1;
    l2_new = keep * l2 + now * l1_new + before * l1;
    filter_out.middleRows(4 * n_, n_) = mom_;
    filter_out.middleRows(5 * n_, n_) = rest_;
    auto t1_new = vector_out.segment(0, n_), t2_new = vector_out.segment(n_, n_), y = vector_out.segment(2 * n_, n_);
    t1_new = keep * t1 + now * tau1 + before * tau0;
    t2_new = keep * t2 + now * t1_new + before * t1;
    if (order_ == 1) {
      phi = bandwidth_ * (mom_ - p1_new) - l1_new;
      y = t1_new;
    } else {
      phi = bandwidth_ * (p1_new - p2_new) - l2_new;
      y = t2_new;
    }
    // the stick indicator's sections (TorqueFilter.step, Coulomb friction in the model), held over the step
    auto g1_new = vector_out.segment(3 * n_, n_), g2_new = vector_out.segment(4 * n_, n_);
    const bool watches = viscous_ >= 0 && stick_speed_ > 0.0;
    if (watches) {
      for (int j = 0; j < n_; ++j) {
        const bool stuck = std::min(std::abs(v0[j]), std::abs(v[j])) < stick_speed_ || sign(v0[j]) != sign(v[j]);
        const double u = stuck ? 1.0 : 0.0;
        g1_new[j] = keep * g1[j] + now * u + before * u;
      }
      g2_new = keep * g2 + now * g1_new + before * g1;
    } else {
      g1_new = g1;
      g2_new = g2;
    }
    vector_out.segment(5 * n_, n_) = watches ? v : v0;  // (a filter not watching keeps its last q̇ as it was)
    // ρ = κ / (tr(Φ Γ Φᵀ) + 1e-6 peak)
    const double seen = trace_metric(theta, slot, phi);
    const double peak_new = std::max(peak, seen);
    const double rho = seen > 0.0 ? rate_ / (seen + 1e-6 * peak_new) : 0.0;
    if (saturated || !may_adapt) return {saturated ? 1 : 0, rho, peak_new};
    if (measured)
      accel_ = a_meas;
    else
      accel_ = (v - v_prev) / h;
    if (!learning_rate(mode, slot, q, v, qd, vd, ad, theta, ref, adapting, phi.data(), y.data(), rho, a_matrix,
                       b_vector, rho_c, dz_))
      return failed;
    z_out.head(p_) = theta + h_euler * dz_;
    if (tail > 0) {  // Learner.tail_rate: a (τ − H¹τ), a (H¹τ − H²τ), …
      const auto zt = z.tail(tail);
      for (int k = 0; k < tail / n_; ++k) {
        const auto input = k == 0 ? CVecRef(tail_rate_) : CVecRef(zt.segment((k - 1) * n_, n_));
        z_out.segment(p_ + k * n_, n_) = zt.segment(k * n_, n_) + h_euler * (bandwidth_ * (input - zt.segment(k * n_, n_)));
      }
    }
    if (!finite(z_out)) return failed;
    auto head = z_out.head(p_);
    for (int k : bounded_) head[k] = std::min(std::max(head[k], lower_[k]), upper_[k]);
    if (logdet_ && !consistent(head)) return failed;
    return {2, rho, peak_new};
  }

  // ẋ = (q̇, q̈, ż) of the continuous closed loop: the law's torque on the plant ``plant_mode`` of ``plant``, q̈ (plus
  // ``noise`` where given) read by the law's update; the torque into ``tau``. False on any failure.
  bool closed_loop(int mode, int slot, CVecRef x, CVecRef qd, CVecRef vd, CVecRef ad, Plant& plant, int plant_mode,
                   bool noisy, CVecRef noise, CVecRef ref, bool adapting, VecRef xdot, VecRef tau) {
    if (x.size() != 2 * n_ + p_ || xdot.size() != 2 * n_ + p_ || noise.size() != n_) return false;
    const auto q = x.head(n_), v = x.segment(n_, n_), z = x.tail(p_);
    if (!plant_motion(mode, q, v, qd, vd, ad, z, plant, plant_mode, noisy, noise, xdot, tau)) return false;
    return rate(mode, slot, q, v, accel_, qd, vd, ad, z, ref, adapting, key_, xdot.tail(p_));
  }

  // Dormand–Prince's stages 2–7 of one step on closed_loop (integrators.DormandPrince._stages) and its error ratio:
  // k [7 × N] holds f(t, x) in its first row and gets the others; the tableau's a [6 × 5], b [6] and e [7];
  // ``desired`` [6 × 3n] the reference (q_d, q̇_d, q̈_d) at the stages' times t + c_i h (i = 1..5) and t + h; x(t + h)
  // into ``x_new``, the last stage's torque into ``tau``. Returns max_k |h (e · k)_k| / (atol_k + rtol max(|x_k|,
  // |x_new_k|)) (DormandPrince.segment's), or -1 on any failure or a value not finite (Python then takes the stages,
  // raising or rejecting as it does).
  double dp_stages(int mode, int slot, double h, CVecRef x, RowRef k, CRowRef a, CVecRef b, CVecRef e,
                   CVecRef atol, double rtol, CRowRef desired, Plant& plant, int plant_mode, CVecRef ref,
                   bool adapting, VecRef x_new, VecRef tau) {
    if (x.size() != 2 * n_ + p_) return -1.0;
    return stages(h, x, k, a, b, e, atol, rtol, desired, x_new, tau,
                  [&](CVecRef xs, CVecRef qd, CVecRef vd, CVecRef ad, VecRef out, VecRef t) {
                    return closed_loop(mode, slot, xs, qd, vd, ad, plant, plant_mode, false, zero_, ref, adapting,
                                       out, t);
                  });
  }

  // dp_stages on closed_loop_learning, the learner's terms (its last observe's Φ, y, ρ, A_w, b_w, ρ_c) held
  double dp_stages_learning(int mode, int slot, double h, CVecRef x, RowRef k, CRowRef a, CVecRef b, CVecRef e,
                            CVecRef atol, double rtol, CRowRef desired, Plant& plant, int plant_mode, CVecRef ref,
                            bool adapting, CRowRef phi, CVecRef y, double rho, CRowRef a_matrix, CVecRef b_vector,
                            double rho_c, VecRef x_new, VecRef tau) {
    return stages(h, x, k, a, b, e, atol, rtol, desired, x_new, tau,
                  [&](CVecRef xs, CVecRef qd, CVecRef vd, CVecRef ad, VecRef out, VecRef t) {
                    return closed_loop_learning(mode, slot, xs, qd, vd, ad, plant, plant_mode, false, zero_, ref,
                                                adapting, phi, y, rho, a_matrix, b_vector, rho_c, out, t);
                  });
  }

  // closed_loop with the learner (composite or concurrent learning, set_learning): x = (q, q̇, θ̂, z's tail), the
  // learning terms at the learner's Φ, y, ρ and A_w, b_w, ρ_c of its last observe (Learner.add_gradient), and the
  // tail's rates, the filter's torque sections from the law's torque (Learner.tail_rate)
  bool closed_loop_learning(int mode, int slot, CVecRef x, CVecRef qd, CVecRef vd, CVecRef ad, Plant& plant,
                            int plant_mode, bool noisy, CVecRef noise, CVecRef ref, bool adapting, CRowRef phi,
                            CVecRef y, double rho, CRowRef a_matrix, CVecRef b_vector, double rho_c, VecRef xdot,
                            VecRef tau) {
    const int tail = order_ * n_;
    if (!learning_ || x.size() != 2 * n_ + p_ + tail || xdot.size() != x.size() || noise.size() != n_ ||
        phi.rows() != n_ || phi.cols() != p_ || y.size() != n_)
      return false;
    if (rho_c > 0.0 && (a_matrix.rows() != p_ || a_matrix.cols() != p_ || b_vector.size() != p_)) return false;
    const auto q = x.head(n_), v = x.segment(n_, n_), theta = x.segment(2 * n_, p_), zt = x.tail(tail);
    if (!finite(x) || !plant_motion(mode, q, v, qd, vd, ad, theta, plant, plant_mode, noisy, noise, xdot, tau))
      return false;
    if (!learning_rate(mode, slot, q, v, qd, vd, ad, theta, ref, adapting, phi.data(), y.data(), rho, a_matrix,
                       b_vector, rho_c, xdot.segment(2 * n_, p_)))
      return false;
    for (int k = 0; k < order_; ++k) {  // a (τ − H¹τ), a (H¹τ − H²τ), …
      const auto input = k == 0 ? CVecRef(tau) : CVecRef(zt.segment((k - 1) * n_, n_));
      xdot.segment(2 * n_ + p_ + k * n_, n_) = bandwidth_ * (input - zt.segment(k * n_, n_));
    }
    return true;
  }

  // Samples k0 <= k < k1 of the sampled loop (t_k = k·period [s]) in the told mode ``mode`` (slot ``slot``), the
  // plant in ``plant_mode`` and no switch inside their periods: the Python loop's measurement, step, log row and
  // plant in one call each. Row r of the reference and noise matrices is sample k0 + r (noise: 0 rows where off);
  // ``accel`` 0 exact q̈, 1 noisy, 2 backward difference. Updates in place the plant (q, v, a_plant), the delayed
  // measurement (prev_q, prev_v), the loop's state (z, v_prev, q_prev, tau_prev) and the bank's row, and logs the
  // samples with k % log_every == 0 from log row ``row``. Returns (samples done, clipped samples since the last
  // log row, the last sample clipped, steps skipped, rows logged, periods, status, samples repeated, samples late,
  // samples clipped, the time of the last fresh sample): status 0 all done, 1 the step of the next sample failed
  // (nothing of it done: the caller redoes it in Python, which raises), 2 a joint went faster than ``max_speed`` in
  // the last sample done. ``late`` [periods] and ``t_fresh`` [s] as RealtimeController's LATE and _t_fresh.
  using Samples = std::tuple<long, long, bool, long, long, std::vector<double>, int, long, long, long, double>;
  Samples sampled(
      long k0, long k1, double period, int mode, int slot, Plant& plant, int plant_mode, int log_mode, int log_used,
      int substeps, CRowRef qd, CRowRef vd, CRowRef ad, CRowRef noise_q, CRowRef noise_v, CRowRef noise_a,
      int accel, bool delay, double max_speed, CVecRef limit, bool limited, double max_gap, double late, double t_fresh,
      std::vector<double> periods, long clipped, VecRef q, VecRef v, VecRef a_plant, VecRef prev_q, VecRef prev_v,
      VecRef z, CVecRef ref, VecRef v_prev, VecRef q_prev, VecRef tau_prev, RowRef bank, long log_every, long row,
      VecRef log_t, RowRef log_q, RowRef log_v, IndexRef log_mode_out, IndexRef log_used_out, RowRef log_tau,
      IndexRef log_saturations, RowRef log_theta) {
    const long count = k1 - k0;
    const bool noisy_q = noise_q.rows() > 0, noisy_v = noise_v.rows() > 0;
    long done = 0, skipped = 0, logged = 0, repeated = 0, lates = 0, clipped_all = 0;
    bool saturated = false;
    if (count <= 0 || qd.rows() < count || vd.rows() < count || ad.rows() < count || (noisy_q && noise_q.rows() < count) ||
        (noisy_v && noise_v.rows() < count) || (accel == 1 && noise_a.rows() < count) || q.size() != n_ ||
        v.size() != n_ || a_plant.size() != n_ || prev_q.size() != n_ || prev_v.size() != n_ || z.size() != p_ ||
        bank.cols() != p_ || slot >= bank.rows() || log_theta.cols() != bank.size() ||
        row + (k1 - 1) / log_every - (k0 - 1) / log_every > log_t.size())
      return {0, clipped, false, 0, 0, periods, 1, 0, 0, 0, t_fresh};
    Vec mq(n_), mv(n_), uq(n_), uv(n_), tau(n_), z_out(p_), a_meas(n_), sorted;
    for (; done < count; ++done) {
      const long k = k0 + done;
      const double t = static_cast<double>(k) * period, t_prev = static_cast<double>(k - 1) * period;
      mq = q;
      if (noisy_q) mq += noise_q.row(done).transpose();
      mv = v;
      if (noisy_v) mv += noise_v.row(done).transpose();
      if (delay) {
        uq = prev_q;
        uv = prev_v;
      } else {
        uq = mq;
        uv = mv;
      }
      if (accel == 0) a_meas = a_plant;
      if (accel == 1) a_meas = a_plant + noise_a.row(done).transpose();
      const double h = t - t_prev, h_fresh = t - t_fresh;
      double gap = std::numeric_limits<double>::infinity(), longest = gap;
      if (!periods.empty()) {
        sorted.resize(static_cast<long>(periods.size()));
        for (size_t i = 0; i < periods.size(); ++i) sorted[static_cast<long>(i)] = periods[i];
        std::sort(sorted.data(), sorted.data() + sorted.size());
        gap = max_gap * sorted[sorted.size() / 2];
        longest = late * sorted[sorted.size() / 2];
      }
      const int code = step(mode, slot, h_fresh, std::min(h_fresh, longest), uq, uv, accel != 2,
                            accel != 2 ? CVecRef(a_meas) : CVecRef(uv), v_prev, q_prev, qd.row(done).transpose(),
                            vd.row(done).transpose(), ad.row(done).transpose(), z, ref, limit, limited,
                            h_fresh <= gap, true, tau, z_out);
      if (code < 0) return {done, clipped, saturated, skipped, logged, periods, 1, repeated, lates, clipped_all, t_fresh};
      // commit, as RealtimeController does
      if (code & 2) {
        z = z_out;
        bank.row(slot) = z.transpose();
      }
      saturated = code & 1;
      const bool stale = code & 4;
      if (!saturated && !stale && h_fresh > gap) ++skipped;
      if (!saturated && !stale && h_fresh <= gap && h_fresh > longest) ++lates;
      repeated += stale && !saturated ? 1 : 0;  // (a clipped sample is counted as clipped)
      clipped_all += saturated ? 1 : 0;
      periods.push_back(h);
      if (periods.size() > 9) periods.erase(periods.begin());
      if (!stale) {
        v_prev = uv;
        q_prev = uq;
        t_fresh = t;
      }
      tau_prev = tau;
      if (delay) {
        prev_q = mq;
        prev_v = mv;
      }
      clipped += saturated ? 1 : 0;
      if (k % log_every == 0) {
        log_t[row + logged] = t;
        log_q.row(row + logged) = q.transpose();
        log_v.row(row + logged) = v.transpose();
        log_mode_out[row + logged] = log_mode;
        log_used_out[row + logged] = log_used;
        log_tau.row(row + logged) = tau.transpose();
        log_saturations[row + logged] = clipped;
        log_theta.row(row + logged) = Eigen::Map<const Eigen::Matrix<double, 1, Eigen::Dynamic>>(bank.data(), bank.size());
        clipped = 0;
        ++logged;
      }
      // the plant over the period, the torque held
      const double t_end = t + period;
      const int steps = static_cast<int>(std::max(1.0, std::ceil(substeps * (t_end - t) / period - 1e-9)));
      plant.rk4(plant_mode, q, v, tau, (t_end - t) / steps, steps);
      if (accel != 2) a_plant = plant.aba(plant_mode, q, v, tau);
      if (!(v.cwiseAbs().maxCoeff() <= max_speed))
        return {done + 1, clipped, saturated, skipped, logged, periods, 2, repeated, lates, clipped_all, t_fresh};
    }
    return {done, clipped, saturated, skipped, logged, periods, 0, repeated, lates, clipped_all, t_fresh};
  }

 private:
  // every vector of the right size and the mode known (else the caller's Python path says what is wrong)
  bool sized(int mode, CVecRef q, CVecRef v, CVecRef qd, CVecRef vd, CVecRef ad, CVecRef z) const {
    const int modes = static_cast<int>(kind_ == 0 ? k0_.size() : lam_.size());
    return mode >= 0 && mode < modes && q.size() == n_ && v.size() == n_ && qd.size() == n_ && vd.size() == n_ &&
           ad.size() == n_ && z.size() == p_;
  }

  // computed torque's q̇_r = q̇_d − λ (q − q_d) into v_r_ (ModeGains.reference_velocity)
  void reference_velocity(int mode, CVecRef q, CVecRef qd, CVecRef vd) {
    v_r_ = vd - slow_[mode].cwiseProduct(q - qd);
  }

  // the gradient's armature and friction entries: the regressor's diagonal columns (armature ``a``, viscous ``w``,
  // Coulomb sign ``v``) times the law's error signal ``y``
  void diagonal_gradient(CVecRef a, CVecRef w, CVecRef v, CVecRef y) {
    gradient_.segment(10 * nb_, n_) = a.cwiseProduct(y);
    if (viscous_ < 0) return;
    for (int j = 0; j < n_; ++j) {
      gradient_[viscous_ + j] = w[j] * y[j];
      gradient_[coulomb_ + j] = sign(v[j]) * y[j];
    }
  }

  void load(CVecRef z) {
    for (int b = 0; b < nb_; ++b)
      est_.inertias[b + 1] = pinocchio::Inertia::FromDynamicParameters(z.segment(10 * b, 10));
    est_.armature = z.segment(10 * nb_, n_);
    if (viscous_ >= 0) {
      est_.damping = z.segment(viscous_, n_);
      est_.friction = z.segment(coulomb_, n_);
    }
  }

  // y = D̂(θ̂, q)⁻¹ r: ABA without gravity (log-det: D̂ positive definite by construction), else CRBA + Cholesky
  bool inverse_inertia(CVecRef q, CVecRef z) {
    load(z);
    if (logdet_) {
      est_.gravity.setZero();
      y_ = ::aba(est_, est_data_, q, zero_, r_);
      est_.gravity = gravity_;
      return finite(y_);
    }
    ::crba(est_, est_data_, q);
    Eigen::LLT<Mat, Eigen::Upper> llt(est_data_.M);
    if (llt.info() != Eigen::Success) return false;
    const Vec pivots = llt.matrixLLT().diagonal();
    if (!(pivots.minCoeff() / pivots.maxCoeff() >= singular_ratio_)) return false;
    y_ = llt.solve(r_);
    return finite(y_);
  }

  // Y's inertial block, q̇_r, q̈_r and s (Slotine–Li), once per key
  void regress(int mode, CVecRef q, CVecRef v, CVecRef qd, CVecRef vd, CVecRef ad, long key) {
    if (key != -1 && key == regressed_ && mode == regressed_mode_) return;
    v_r_.noalias() = vd - lam_[mode] * (q - qd);
    a_r_.noalias() = ad - lam_[mode] * (v - vd);
    s_ = v - v_r_;
    q_ = q;
    regressed_ = key;
    regressed_mode_ = mode;
    if (passes_.ready()) {  // the same bilinear form in one sweep (passes.hpp)
      passes_.slotine(model_, data_, q, v, v_r_, a_r_, block_);
      return;
    }
    block_ = ::regressor(model_, data_, q_, zero_, a_r_);
    va_ = v + v_r_;
    vb_ = v - v_r_;
    tmp_ = ::regressor(model_, data_, q_, va_, zero_);
    tmp_ -= ::regressor(model_, data_, q_, vb_, zero_);
    tmp_ *= 0.25;
    block_ += tmp_;
  }

  // dz's inertial block = −γ_b H_b(θ̂)⁻¹ g_b per body: H⁻¹g = E⁺ vec(J G J), vec G = E(EᵀE)⁻¹ g
  void natural(CVecRef z, int slot, VecRef dz) const {
    for (int b = 0; b < nb_; ++b) {
      const pseudo::Vec10 out =
          maps_.natural(maps_.pseudo_inertia(z.segment<10>(10 * b)), gradient_.segment<10>(10 * b));
      for (int i = 0; i < 10; ++i) dz[10 * b + i] = -body_gain_(slot, 10 * b + i) * out[i];
    }
  }

  // the free model (gravity off: D(q) q̇'s regressor) and the buffers of ``pieces``
  void prepare_pieces() {
    free_ = model_;
    free_.gravity.setZero();
    free_data_ = Data(free_);
    mom_ = rest_ = RowMat::Zero(n_, p_);
    reg_ = RowMat::Zero(n_, 10 * nb_);
    pieces_ready_ = true;
  }

  // controllers.momentum.MomentumRegressor.at (TorqueFilter.pieces): Y_p (p = Y_p θ, momentum) into mom_ and
  // Y_ℓ (ℓ = Y_ℓ θ, τ = ṗ − ℓ) into rest_
  void pieces(CVecRef q, CVecRef v) {
    constexpr double kDelta = 1e-5;  // momentum.DELTA
    const int inertial = 10 * nb_;
    q_ = q;
    v_ = v;
    mom_.setZero();
    rest_.setZero();
    if (passes_.ready()) {  // exact, in one sweep (passes.hpp)
      passes_.momentum(model_, data_, q, v, mom_.leftCols(inertial), rest_.leftCols(inertial));
      for (int j = 0; j < n_; ++j) mom_(j, inertial + j) = v[j];
      if (viscous_ >= 0)
        for (int j = 0; j < n_; ++j) {
          rest_(j, viscous_ + j) = -v[j];
          rest_(j, coulomb_ + j) = -sign(v[j]);
        }
      return;
    }
    mom_.leftCols(inertial) = ::regressor(free_, free_data_, q_, zero_, v_);
    for (int j = 0; j < n_; ++j) mom_(j, inertial + j) = v[j];
    const double speed = std::sqrt(v.dot(v));
    if (speed > 0.0) {  // Ḋ q̇, a central difference along q̇
      va_ = q + (kDelta / speed) * v;
      vb_ = q - (kDelta / speed) * v;
      reg_ = ::regressor(free_, free_data_, va_, zero_, v_);
      reg_ -= ::regressor(free_, free_data_, vb_, zero_, v_);
      reg_ *= speed / (2.0 * kDelta);
      rest_.leftCols(inertial) = reg_;
    }
    rest_.leftCols(inertial) -= ::regressor(model_, data_, q_, v_, zero_);
    if (viscous_ >= 0)
      for (int j = 0; j < n_; ++j) {
        rest_(j, viscous_ + j) = -v[j];
        rest_(j, coulomb_ + j) = -sign(v[j]);
      }
  }

  // tr(Φ Γ Φᵀ) of the slot's metric at θ̂ (BankLaw.directions of Φ's rows, summed against Φ)
  double trace_metric(CVecRef theta, int slot, const Eigen::Ref<const RowMat>& phi) const {
    double out = 0.0;
    const int inertial = 10 * nb_;
    for (int r = 0; r < n_; ++r)
      for (int k = logdet_ ? inertial : 0; k < p_; ++k) out += phi(r, k) * gamma_(slot, k) * phi(r, k);
    if (!logdet_) return out;
    for (int b = 0; b < nb_; ++b) {  // each body's J once, for all of Φ's rows
      const pseudo::Mat4 j = maps_.pseudo_inertia(theta.segment<10>(10 * b));
      for (int r = 0; r < n_; ++r) {
        const pseudo::Vec10 d = maps_.natural(j, phi.row(r).segment<10>(10 * b));
        for (int i = 0; i < 10; ++i) out += phi(r, 10 * b + i) * body_gain_(slot, 10 * b + i) * d[i];
      }
    }
    return out;
  }

  // Learner.add_gradient: g += ρ Φᵀ(Φ θ̂ − y) + ρ_c (A θ̂ − b)
  // The continuous loops' plant: the law's torque into ``tau``, q̈ by ABA on ``plant_mode`` into ``accel_`` (plus
  // the measurement's noise where ``noisy``) and (q̇, q̈) into the head of ``xdot``; false on a size or a value
  bool plant_motion(int mode, CVecRef q, CVecRef v, CVecRef qd, CVecRef vd, CVecRef ad, CVecRef theta, Plant& plant,
                    int plant_mode, bool noisy, CVecRef noise, VecRef xdot, VecRef tau) {
    if (!plant.sized(plant_mode, q, v, tau)) return false;
    ++key_;
    if (!torque(mode, q, v, qd, vd, ad, theta, key_, tau)) return false;
    accel_ = plant.aba(plant_mode, q, v, tau);
    xdot.head(n_) = v;
    xdot.segment(n_, n_) = accel_;
    if (noisy) accel_ += noise;
    return finite(accel_);
  }

  // rate() at q̈ = ``accel_`` with the learner's terms (add_learning) at Φ, y [n × p, n], ρ and A_w, b_w, ρ_c
  bool learning_rate(int mode, int slot, CVecRef q, CVecRef v, CVecRef qd, CVecRef vd, CVecRef ad, CVecRef theta,
                     CVecRef ref, bool adapting, const double* phi, const double* y, double rho, CRowRef a_matrix,
                     CVecRef b_vector, double rho_c, VecRef dz) {
    learn_phi_ = phi;
    learn_y_ = y;
    learn_rho_ = rho;
    learn_rho_c_ = rho_c;
    learn_a_ = rho_c > 0.0 ? a_matrix.data() : nullptr;
    learn_b_ = rho_c > 0.0 ? b_vector.data() : nullptr;
    learn_ = this;
    const bool rated = rate(mode, slot, q, v, accel_, qd, vd, ad, theta, ref, adapting, key_, dz);
    learn_ = nullptr;
    return rated;
  }

  void add_learning(CVecRef z) {
    const auto theta = z.head(p_);
    if (learn_rho_ > 0.0) {
      Eigen::Map<const RowMat> phi(learn_phi_, n_, p_);
      Eigen::Map<const Vec> y(learn_y_, n_);
      eps_.noalias() = phi * theta;
      eps_ -= y;
      gradient_.noalias() += learn_rho_ * (phi.transpose() * eps_);
    }
    if (learn_rho_c_ > 0.0 && learn_a_ != nullptr) {
      Eigen::Map<const RowMat> a(learn_a_, p_, p_);
      Eigen::Map<const Vec> b(learn_b_, p_);
      stack_.noalias() = a * theta;
      stack_ -= b;
      gradient_ += learn_rho_c_ * stack_;
    }
  }

  // the stages and error ratio of dp_stages on the right-hand side ``rhs(x, q_d, q̇_d, q̈_d, ẋ, τ)``
  template <typename Rhs>
  double stages(double h, CVecRef x, RowRef k, CRowRef a, CVecRef b, CVecRef e, CVecRef atol, double rtol,
                CRowRef desired, VecRef x_new, VecRef tau, Rhs&& rhs) {
    const Eigen::Index size = x.size();
    if (k.rows() != 7 || k.cols() != size || a.rows() < 6 || a.cols() < 5 || b.size() < 6 || e.size() != 7 ||
        atol.size() != size || desired.rows() != 6 || desired.cols() != 3 * n_ || x_new.size() != size ||
        tau.size() != n_)
      return -1.0;
    if (stage_x_.size() != size) stage_x_ = stage_f_ = stage_sum_ = Vec::Zero(size);
    for (int i = 1; i < 7; ++i) {
      stage_sum_.setZero();  // x + h (a_i· k), as x + h * (a[i, :i] @ k[:i]); the last stage at x + h (b · k)
      for (int j = 0; j < std::min(i, 6); ++j) stage_sum_ += (i < 6 ? a(i, j) : b[j]) * k.row(j).transpose();
      stage_x_ = x + h * stage_sum_;
      if (i == 6) x_new = stage_x_;
      const auto d = desired.row(i - 1);
      if (!rhs(stage_x_, d.segment(0, n_).transpose(), d.segment(n_, n_).transpose(),
               d.segment(2 * n_, n_).transpose(), stage_f_, tau))
        return -1.0;
      k.row(i) = stage_f_.transpose();
    }
    stage_sum_.noalias() = k.transpose() * e;  // the error estimate h (e · k), against atol + rtol max(|x|, |x_new|)
    double ratio = 0.0;
    for (Eigen::Index c = 0; c < size; ++c) {
      const double scale = atol[c] + rtol * std::max(std::abs(x[c]), std::abs(x_new[c]));
      const double r = std::abs(h * stage_sum_[c]) / scale;
      if (std::isnan(r)) return -1.0;  // (NumPy's max would be NaN: a stage not finite)
      ratio = std::max(ratio, r);
    }
    return std::isfinite(ratio) ? ratio : -1.0;
  }

  Model model_;
  Data data_;
  Model est_;
  Data est_data_;
  Model scratch_;  // mode_inertias' model, each mode's estimate loaded in turn
  Data scratch_data_;
  int kind_, nb_, viscous_, coulomb_, n_ = 0, p_ = 0;
  std::vector<Vec> k0_, k1_;
  std::vector<RowMat> btp_q_, btp_v_, lam_, kd_;
  std::vector<Vec> slow_;
  RowMat gamma_, body_gain_;
  bool logdet_;
  double sigma_, dead_zone_;
  Vec lower_, upper_;
  std::vector<int> bounded_;
  pseudo::Maps maps_;  // a body's pseudo-inertia maps (pseudo.hpp)
  double singular_ratio_;
  pinocchio::Motion gravity_;
  RowMat block_, tmp_;
  Vec zero_, gradient_, q_, v_, w_a_, va_, vb_, v_r_, a_r_, s_, a_q_, r_, y_, accel_, dz_;
  bool learning_ = false, pieces_ready_ = false, scratch_ready_ = false;
  passes::Passes passes_;
  Model free_;
  Data free_data_;
  double bandwidth_ = 0.0, rate_ = 0.0, stick_speed_ = 0.0;
  int order_ = 2;
  RowMat mom_, rest_, reg_;
  Vec tail_rate_, eps_, stack_, stage_x_, stage_f_, stage_sum_;
  const Law* learn_ = nullptr;  // set during learn_step's rate(): the learning terms below are added
  const double *learn_phi_ = nullptr, *learn_y_ = nullptr, *learn_a_ = nullptr, *learn_b_ = nullptr;
  double learn_rho_ = 0.0, learn_rho_c_ = 0.0;
  long regressed_ = -1, key_ = -(1L << 40);  // -1: no cache; the step's own keys count up from -2^40
  int regressed_mode_ = -1;
};

// Analysis after a run (V's terms at every logged sample), batched: the log-det Bregman divergence
// d(π*‖π̂) = log det Ĵ − log det J* + tr(Ĵ⁻¹ J*) − 4 of each row pair of ``truth`` and ``estimate`` [rows × 10], NaN
// where a pseudo-inertia is not positive definite (the caller then computes it in Python)
Vec bregman(CRowRef truth, CRowRef estimate, CRowRef e_t) {
  Vec out(truth.rows());
  Eigen::Matrix4d j_true, j_hat;
  for (Eigen::Index r = 0; r < truth.rows(); ++r) {
    Eigen::Map<Eigen::Matrix<double, 1, 16>>(j_true.data()) = truth.row(r) * e_t;
    Eigen::Map<Eigen::Matrix<double, 1, 16>>(j_hat.data()) = estimate.row(r) * e_t;
    Eigen::LLT<Eigen::Matrix4d> hat(j_hat), tru(j_true);
    if (hat.info() != Eigen::Success || tru.info() != Eigen::Success) {
      out[r] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    const double logdet_hat = 2.0 * hat.matrixLLT().diagonal().array().log().sum();
    const double logdet_true = 2.0 * tru.matrixLLT().diagonal().array().log().sum();
    out[r] = logdet_hat - logdet_true + hat.solve(j_true).trace() - 4.0;
  }
  return out;
}

// ½ sᵀ D(q) s at every row of q and s [rows × nv], D by CRBA on ``model`` (armature included)
Vec kinetic(nb::handle model, CRowRef q, CRowRef s) {
  const Model m = model_of(model);
  Data d(m);
  Vec out(q.rows()), qr(m.nq), sr(m.nv);
  for (Eigen::Index r = 0; r < q.rows(); ++r) {
    qr = q.row(r).transpose();
    sr = s.row(r).transpose();
    ::crba(m, d, qr);
    out[r] = 0.5 * sr.dot(d.M.selfadjointView<Eigen::Upper>() * sr);
  }
  return out;
}

// A history stack's offer (estimators.Stack.absorb): the R of a QR of [R; X], ``r`` the stack's rows [rows × (p+1)],
// upper trapezoidal (row i zero before column i), ``x`` the k new rows [k × (p+1)], written to ``out`` [min(rows + k,
// p + 1) × (p+1)]. Householder reflectors with LAPACK's conventions (dlarfg: β = −sign(α)‖(α, x)‖, no reflection
// where x = 0), each touching only the pivot row and the rows below it that can be non-zero, so O(k p²) for a full
// stack. Returns false (nothing written) on a shape that does not fit, rows that are not upper trapezoidal (a stack
// written by hand: Python's dense QR takes it) or a value that is not finite.
// loop.input_bounds.InputBounds.inside: |q̇_j| ≤ speed_j and low_j ≤ q_j ≤ high_j on every joint (NaN fails each
// test, a size that differs fails all)
bool inside(CVecRef q, CVecRef v, CVecRef low, CVecRef high, CVecRef speed) {
  const Eigen::Index n = q.size();
  if (v.size() != n || low.size() != n || high.size() != n || speed.size() != n) return false;
  for (Eigen::Index j = 0; j < n; ++j)
    if (!(std::abs(v[j]) <= speed[j]) || !(q[j] >= low[j]) || !(q[j] <= high[j])) return false;
  return true;
}

// simulation.health.HealthMonitor.step within a window, in place: e = (q − q_d)², acc += e, and the extremes of q
// (qmax, qmin) and of q_d (dmax, dmin) as NumPy's maximum and minimum (NaN propagates); false (nothing written) on a
// size it cannot take
bool accumulate(CVecRef q, CVecRef qd, VecRef e, VecRef acc, VecRef qmax, VecRef qmin, VecRef dmax, VecRef dmin) {
  const Eigen::Index n = q.size();
  if (qd.size() != n || e.size() != n || acc.size() != n || qmax.size() != n || qmin.size() != n ||
      dmax.size() != n || dmin.size() != n)
    return false;
  const auto most = [](double a, double b) { return std::isnan(a) || std::isnan(b) ? a + b : std::max(a, b); };
  const auto least = [](double a, double b) { return std::isnan(a) || std::isnan(b) ? a + b : std::min(a, b); };
  for (Eigen::Index j = 0; j < n; ++j) {
    const double d = q[j] - qd[j];
    e[j] = d * d;
    acc[j] += e[j];
    qmax[j] = most(qmax[j], q[j]);
    qmin[j] = least(qmin[j], q[j]);
    dmax[j] = most(dmax[j], qd[j]);
    dmin[j] = least(dmin[j], qd[j]);
  }
  return true;
}

bool absorb(CRowRef r, CRowRef x, RowRef out) {
  const Eigen::Index rows = r.rows(), k = x.rows(), n = x.cols(), m = rows + k;
  const Eigen::Index kept = std::min(m, n);
  if ((rows > 0 && r.cols() != n) || rows > n || out.rows() != kept || out.cols() != n || !r.allFinite() ||
      !x.allFinite()) {
    return false;
  }
  for (Eigen::Index i = 1; i < rows; ++i) {
    if ((r.row(i).head(i).array() != 0.0).any()) return false;
  }
  RowMat a(m, n);
  if (rows > 0) a.topRows(rows) = r;
  a.bottomRows(k) = x;
  Vec v(m), w(n);
  for (Eigen::Index j = 0; j < kept; ++j) {
    const Eigen::Index lo = std::max(j + 1, rows);  // the rows below the pivot that can be non-zero in column j
    double xnorm = 0.0;
    for (Eigen::Index i = lo; i < m; ++i) xnorm = std::hypot(xnorm, a(i, j));
    if (xnorm == 0.0) continue;  // H = I
    const double alpha = a(j, j);
    const double beta = -std::copysign(std::hypot(alpha, xnorm), alpha);
    const double tau = (beta - alpha) / beta, scale = 1.0 / (alpha - beta);
    for (Eigen::Index i = lo; i < m; ++i) {
      v[i] = a(i, j) * scale;
      a(i, j) = 0.0;
    }
    a(j, j) = beta;
    for (Eigen::Index c = j + 1; c < n; ++c) w[c] = a(j, c);
    for (Eigen::Index i = lo; i < m; ++i) {
      for (Eigen::Index c = j + 1; c < n; ++c) w[c] += v[i] * a(i, c);
    }
    for (Eigen::Index c = j + 1; c < n; ++c) a(j, c) -= tau * w[c];
    for (Eigen::Index i = lo; i < m; ++i) {
      const double tv = tau * v[i];
      for (Eigen::Index c = j + 1; c < n; ++c) a(i, c) -= tv * w[c];
    }
  }
  out = a.topRows(kept).triangularView<Eigen::Upper>();
  return true;
}

void bind_detector(nb::module_& m);  // detect.cpp
void bind_reload(nb::module_& m);  // reload.cpp

NB_MODULE(_core, m) {
  m.doc() = "piecewise_adaptive's compiled core (laws and plant in C++ on Pinocchio)";
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
  m.attr("interface") = 8;  // piecewise_adaptive.native.INTERFACE: raised with every change of a signature or a result
  m.attr("consistency_floor") = kConsistencyFloor;
  nb::class_<Law>(m, "Law")
      .def(nb::init<nb::handle, nb::handle, int, int, int, int, std::vector<Vec>, std::vector<Vec>,
                    std::vector<RowMat>, std::vector<RowMat>, std::vector<RowMat>, std::vector<RowMat>, RowMat,
                    RowMat, bool, double, double, Vec, Vec, RowMat, RowMat, RowMat, double>())
      .def("torque", &Law::torque)
      .def("rate", &Law::rate)
      .def("post_step", &Law::post_step)
      .def("consistent", &Law::consistent)
      .def("step", &Law::step)
      .def("set_learning", &Law::set_learning)
      .def("learn_step", &Law::learn_step)
      .def("momentum_pieces", &Law::momentum_pieces)
      .def("mode_inertias", &Law::mode_inertias)
      .def("use_passes", &Law::use_passes)
      .def("metric_trace", &Law::metric_trace)
      .def("closed_loop", &Law::closed_loop)
      .def("dp_stages", &Law::dp_stages)
      .def("dp_stages_learning", &Law::dp_stages_learning)
      .def("closed_loop_learning", &Law::closed_loop_learning)
      .def("sampled", &Law::sampled)
      .def_prop_ro("n", &Law::n)
      .def_prop_ro("p", &Law::p);
  m.def("bregman", &bregman);
  m.def("inside", &inside);
  m.def("accumulate", &accumulate);
  m.def("kinetic", &kinetic);
  m.def("absorb", &absorb);
  nb::class_<Plant>(m, "Plant")
      .def(nb::init<nb::list, std::vector<Vec>, std::vector<Vec>>())
      .def("accel", &Plant::accel)
      .def("rk4", &Plant::rk4);
  bind_detector(m);
  bind_reload(m);
}
