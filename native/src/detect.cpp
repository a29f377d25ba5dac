// A detecting law's detector step on the compiled core: controllers.detection.Detector.observe and its
// change_test.ChangeTest, for the steps whose decision keeps the mode in use (nearly all of them). Same maths,
// same order of operations as the Python detector, which stays the reference. A step that switches between known
// modes returns the mode chosen (and how: the caller sets the clocks as Detector.observe does); one that would take
// up a new payload (or create a slot) or leave a mode a hint rules out returns -1 and writes nothing the caller
// keeps, and the caller runs Python's observe on the untouched state instead (tests compare both).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/tuple.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <vector>

namespace nb = nanobind;

namespace {

using Vec = Eigen::VectorXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using CVecRef = Eigen::Ref<const Vec>;
using VecRef = Eigen::Ref<Vec>;
using CRowRef = Eigen::Ref<const RowMat>;

// the settings vector's entries (compiled_detector.SETTINGS, in this order)
enum Setting {
  kAlpha, kBeta, kForgetting, kBandwidth, kNovelty, kNoveltyDwell, kDwell, kHysteresis, kMargin, kThreshold,
  kLearnTime, kPrior, kResolution, kWinsor, kMeasureTime, kTrack, kMedian, kSettings
};

// detection.Detector.observe's step of h [s] at q̇ = v under the held ``torque`` [N·m] from the detector's state (the
// arguments named as its attributes; ``used_for`` before this step's h; ``spread`` ChangeTest.spread; ``left`` the
// mode the last switch left, -1 for none), the regressors (``mom``, ``rest``) = (Y_p, Y_ℓ) at the step's state and
// every mode's D_i(q) [k × n·n, row-major]
// (``inertias``, MomentumRegressor.inertias); ``allowed`` [modes]: 1 for the modes the hint allows (all without one), ``hinted`` whether
// a hint was given, ``automatic`` [modes]: 1 for the slots detection may create (Detector.auto). The new state goes
// into ``out``, in the order of compiled_detector.LAYOUT: p, β, w_p, w_β [modes × joints each], w_u [joints], memory,
// index, floors [modes], the test's noise [modes × 2 × joints], measured [modes], evidence and score [modes × 2],
// spread [joints]. Returns (mode, power, unexplained, alone) where the mode in use stays, (i, ...) where the index
// rule switches to mode i, (k + i, ...) where the sequential test does (its evidence reset), (-1, ...) where Python
// must decide the step.
std::tuple<int, double, double, bool> detect_step(
    CRowRef est, CRowRef mom, CRowRef rest, CRowRef inertias, int smooth, int coulomb, CVecRef v, CVecRef torque, double h,
    CRowRef p_last, CRowRef beta_last, CVecRef v_last, CVecRef v_before, CVecRef v_oldest, CRowRef w_p,
    CRowRef w_beta, CVecRef w_u, CVecRef memory, CVecRef index, double power, CVecRef floors, double age, double since, CVecRef used_for, double unexplained,
    int mode, int left, CVecRef allowed, bool hinted, CVecRef automatic, CRowRef noise, CVecRef measured, CRowRef evidence,
    CRowRef score, CVecRef spread, CVecRef s, VecRef out) {
  constexpr std::tuple<int, double, double, bool> python{-1, 0.0, 0.0, false};
  const Eigen::Index k = est.rows(), n = mom.rows(), np = est.cols();
  const Eigen::Index kn = k * n;
  if (s.size() != kSettings || mode < 0 || mode >= k || mom.cols() != np || rest.rows() != n || rest.cols() != np ||
      inertias.rows() != k || inertias.cols() != n * n ||
      smooth > np || coulomb + n > np || v.size() != n || torque.size() != n || p_last.rows() != k ||
      p_last.cols() != n || beta_last.rows() != k || beta_last.cols() != n || v_last.size() != n ||
      w_p.rows() != k || w_p.cols() != n || w_beta.rows() != k || w_beta.cols() != n || w_u.size() != n ||
      memory.size() != k || index.size() != k || floors.size() != k || used_for.size() != k ||
      allowed.size() != k || automatic.size() != k || noise.rows() != k || noise.cols() != 2 * n ||
      measured.size() != k || evidence.rows() != k || evidence.cols() != 2 || score.rows() != k ||
      score.cols() != 2 || v_before.size() != n || v_oldest.size() != n || spread.size() != n ||
      out.size() != 6 * kn + 2 * n + 8 * k ||
      !(h > 0.0))
    return python;
  double* o = out.data();
  Eigen::Map<RowMat> p(o, k, n), beta(o + kn, k, n), wp(o + 2 * kn, k, n), wb(o + 3 * kn, k, n);
  Eigen::Map<Vec> wu(o + 4 * kn, n), mem(o + 4 * kn + n, k), idx(o + 4 * kn + n + k, k),
      fl(o + 4 * kn + n + 2 * k, k);
  Eigen::Map<RowMat> nz(o + 4 * kn + n + 3 * k, k, 2 * n);
  Eigen::Map<Vec> meas(o + 6 * kn + n + 3 * k, k);
  Eigen::Map<RowMat> ev(o + 6 * kn + n + 4 * k, k, 2), sc(o + 6 * kn + n + 6 * k, k, 2);
  Eigen::Map<Vec> jit(o + 6 * kn + n + 8 * k, n);  // the spread
  for (Eigen::Index j = 0; j < n; ++j) {  // ChangeTest.measure_velocity: the median size of q̇'s third difference
    const double x = std::abs(v[j] - 3.0 * v_last[j] + 3.0 * v_before[j] - v_oldest[j]), m = spread[j];
    jit[j] = m > 0.0 ? m * std::exp(s[kTrack] * h * double((x > m) - (x < m))) : x;
  }
  fl = floors;
  nz = noise;
  meas = measured;
  ev = evidence;
  sc = score;

  // every mode's p = Y_p θ̂_i and β = −Y_ℓ θ̂_i over the columns before F_c (Detector._balances), then the residual;
  // a created slot not taken up yet keeps its (copied) values (Detector._models_at)
  std::vector<double> ms(n), raw(kn), res(kn);
  for (Eigen::Index j = 0; j < n; ++j) {  // momentum.mean_sign
    const double d = v[j] - v_last[j];
    ms[j] = d != 0.0 ? (std::abs(v[j]) - std::abs(v_last[j])) / d : double((v_last[j] > 0.0) - (v_last[j] < 0.0));
  }
  const double keep = std::exp(-s[kBandwidth] * h), forget = std::exp(-s[kForgetting] * h);
  for (Eigen::Index j = 0; j < n; ++j) wu[j] = keep * w_u[j] + (1.0 - keep) * torque[j];
  double uu = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) uu += wu[j] * wu[j];
  const double pw = forget * power + (1.0 - forget) * uu;
  for (Eigen::Index i = 0; i < k; ++i) {
    double e2 = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      double a = 0.0, b = 0.0;
      for (Eigen::Index c = 0; c < np; ++c) a += est(i, c) * mom(j, c);
      for (Eigen::Index c = 0; c < smooth; ++c) b += est(i, c) * rest(j, c);
      const bool idle = automatic[i] != 0.0 && used_for[i] == 0.0 && i != mode;
      p(i, j) = idle ? p_last(i, j) : a;
      beta(i, j) = idle ? beta_last(i, j) : -b;
      double step = 0.5 * (beta(i, j) + beta_last(i, j));
      if (coulomb >= 0) step += est(i, coulomb + j) * ms[j];
      const double dp = p(i, j) - p_last(i, j);
      raw[i * n + j] = dp / h + step - torque[j];
      wp(i, j) = keep * w_p(i, j) + ((1.0 - keep) / h) * dp;
      wb(i, j) = keep * w_beta(i, j) + (1.0 - keep) * step;
      const double r = wp(i, j) + wb(i, j) - wu[j];
      res[i * n + j] = r;
      e2 += r * r;
    }
    e2 /= pw + 1e-12;
    mem[i] = forget * memory[i] + (1.0 - forget) * e2;
    idx[i] = s[kAlpha] * e2 + s[kBeta] * mem[i];
  }
  if (!out.head(4 * kn + n + 2 * k).allFinite() || !std::isfinite(pw)) return python;  // (floors may be NaN)

  const double lt = s[kLearnTime], novelty = s[kNovelty], inf = std::numeric_limits<double>::infinity();
  const double before = index[mode], now = since + h, aged = age + h, slow = std::exp(-h);
  Vec used = used_for;
  used[mode] += h;
  int count = 0;
  for (Eigen::Index i = 0; i < k; ++i) count += allowed[i] != 0.0;
  const bool alone = count == 1;
  const auto kept = [&](double unexplained_now) { return std::make_tuple(mode, pw, unexplained_now, alone); };
  if (hinted && allowed[mode] == 0.0) return python;  // the hint rules the mode in use out
  if (aged < 1.0 / s[kBandwidth] + 1.0 / s[kForgetting]) return kept(unexplained);  // the filters still filling
  const auto learnt = [&](Eigen::Index i) { return allowed[i] != 0.0 && used[i] >= lt; };
  const auto candidate = [&](Eigen::Index i) { return i == mode || learnt(i); };
  const auto noise_floor = [&]() {  // Detector.noise
    double least = inf;
    for (Eigen::Index i = 0; i < k; ++i)
      if (!std::isnan(fl[i])) least = std::min(least, fl[i]);
    return least == inf ? 0.0 : least;
  };
  const auto reference = [&](Eigen::Index i, double floor) {  // Detector._reference
    bool none = true;
    for (Eigen::Index j = 0; j < k; ++j) none = none && std::isnan(fl[j]);
    return none ? inf : std::isnan(fl[i]) ? floor : fl[i];
  };
  const auto best_candidate = [&]() {  // argmin of the index over the candidates, the first of equals
    Eigen::Index best = -1;
    for (Eigen::Index i = 0; i < k; ++i)
      if (candidate(i) && (best < 0 || idx[i] < idx[best])) best = i;
    return best;
  };
  const double current = idx[mode];
  if (used[mode] >= lt) {  // its floor, from learnt models only
    const double own = fl[mode];
    if (std::isnan(own) || current <= novelty * own)
      fl[mode] = std::max(std::isnan(own) ? current : slow * own + (1.0 - slow) * current, s[kResolution]);
  }
  const double floor = noise_floor();
  bool explained = false;
  for (Eigen::Index i = 0; i < k; ++i)
    if (candidate(i) && idx[i] <= novelty * reference(i, floor)) explained = true;
  const bool learning = used[mode] < lt;
  const bool settling = current < before * std::sqrt(forget);
  double unexplained_now = unexplained;
  if (explained || learning)
    unexplained_now = 0.0;
  else if (!settling)
    unexplained_now += h;
  const auto fresh = [&](Eigen::Index i) { return allowed[i] != 0.0 && used[i] == 0.0; };
  if (unexplained_now >= s[kNoveltyDwell]) {
    for (Eigen::Index i = 0; i < k; ++i)
      if (fresh(i)) return python;  // a new payload
    if (best_candidate() == mode) {  // none better, none new: its model is the best there is
      fl[mode] = std::max(current, s[kResolution]);
      unexplained_now = 0.0;
    }
  }
  if (used[mode] >= lt) {  // Detector._tested: the sequential test against the learnt modes and the priors
    const bool prior = s[kPrior] != 0.0, carry = s[kPrior] == 2.0;  // new_from: closest, prior, transferred
    if (current <= novelty * reference(mode, noise_floor())) {  // ChangeTest.measure of the mode's own residuals
      const double least = s[kResolution] * pw / double(n);
      const double weight = std::max(1.0 - std::exp(-h), h / (measured[mode] + h));
      const bool seen = measured[mode] > 0.0, ready = measured[mode] >= s[kMeasureTime];
      for (Eigen::Index c = 0; c < 2; ++c)
        for (Eigen::Index j = 0; j < n; ++j) {
          const double r = c == 0 ? raw[mode * n + j] : res[mode * n + j];
          double x = r * r;
          const double known = seen ? noise(mode, c * n + j) : x;
          if (ready) x = std::min(x, s[kWinsor] * known);
          nz(mode, c * n + j) = std::max(known + weight * (x - known), least);
        }
      meas[mode] += h;
    }
    if (meas[mode] >= s[kMeasureTime]) {  // ChangeTest.update
      if (measured[mode] >= s[kMeasureTime]) {  // change_test.carried: the raw residual of each mode used before
        // (a learnt model; with new_from "transferred" each declared one too, the learnt arm's) in the mode in use's
        // noise, ρ_i + share ⊙ (D_m D_i⁻¹ ρ_i − ρ_i), share from ChangeTest.share
        Eigen::MatrixXd dm(n, n), di(n, n);
        const auto inertia = [&](Eigen::Index i, Eigen::MatrixXd& d) {
          for (Eigen::Index r = 0; r < n; ++r)
            for (Eigen::Index c = 0; c < n; ++c) d(r, c) = inertias(i, r * n + c);
        };
        inertia(mode, dm);
        const double scale = 1.0 / (s[kMedian] * s[kMedian] * 20.0);  // ChangeTest.jitter: (spread / MEDIAN√20)²
        const Vec jitter = (jit.array() * jit.array() * scale).matrix();
        const Vec share = ((dm.array() * dm.array()).matrix() * (2.0 * jitter / (h * h))).cwiseQuotient(
            noise.row(mode).head(n).transpose()).unaryExpr(
            [](double x) { return std::isnan(x) ? 0.0 : std::min(1.0, x); });
        for (Eigen::Index i = 0; i < k; ++i) {
          if (i == mode || allowed[i] == 0.0 || !(used[i] > 0.0 || (carry && automatic[i] == 0.0))) continue;
          inertia(i, di);
          const Eigen::LLT<Eigen::MatrixXd> llt(di);
          if (llt.info() != Eigen::Success) continue;  // (not positive definite: left as it is)
          Eigen::Map<Vec> r(raw.data() + i * n, n);
          const Vec rho = r;
          r = rho + share.cwiseProduct(dm * llt.solve(rho) - rho);
        }
      }
      const double scales[2] = {1.0, (1.0 - keep) / (1.0 + keep)}, cap = 0.5 * s[kThreshold];
      ev.setZero();
      sc.setZero();
      bool won = false;
      for (Eigen::Index i = 0; i < k; ++i) {
        // a learnt mode, one used for less than learn_time (a visit cut short), or (new_from "prior") a declared one
        // never used
        const bool short_visit = allowed[i] != 0.0 && used[i] > 0.0 && used[i] < lt;
        if (i == mode || !(learnt(i) || short_visit || (prior && fresh(i) && automatic[i] == 0.0))) continue;
        for (Eigen::Index c = 0; c < 2; ++c) {
          const std::vector<double>& rho = c == 0 ? raw : res;
          double sum = 0.0;
          for (Eigen::Index j = 0; j < n; ++j) {
            const double a = rho[mode * n + j], b = rho[i * n + j];
            sum += (a * a - b * b) * (0.5 / nz(mode, c * n + j));
          }
          const double llr = scales[c] * sum;
          ev(i, c) = std::max(0.0, evidence(i, c) + std::min(llr, cap));
          sc(i, c) = std::max(0.0, score(i, c) + llr);
          won = won || ev(i, c) >= s[kThreshold];
        }
      }
      if (!ev.allFinite() || !sc.allFinite()) return python;
      if (!won) return kept(unexplained_now);
      // a switch (ChangeTest.update's winners, Detector._tested's choice): of the learnt winners the one with the
      // most evidence before the cap (the first of equals), else the first winner; within the dwell only a learnt
      // winner on the raw channel, ranked by it (the filtered channel remembers the samples before the last switch),
      // and not ``left``, the mode the last switch left (two wrong models alternating); every candidate starts again
      const bool settled = now >= s[kDwell];
      const Eigen::Index channels = settled ? 2 : 1;
      const auto strength = [&](Eigen::Index i) { return channels == 2 ? std::max(sc(i, 0), sc(i, 1)) : sc(i, 0); };
      Eigen::Index winner = -1, first = -1;
      for (Eigen::Index i = 0; i < k; ++i) {
        if ((settled ? std::max(ev(i, 0), ev(i, 1)) : ev(i, 0)) < s[kThreshold]) continue;  // (not tested: 0)
        if (first < 0) first = i;
        if (used[i] >= lt && (settled || i != left) && (winner < 0 || strength(i) > strength(winner))) winner = i;
      }
      if (winner < 0 && !settled) return kept(unexplained_now);
      ev.setZero();
      sc.setZero();
      return {static_cast<int>(k + (winner >= 0 ? winner : first)), pw, 0.0, alone};
    }
  }
  const Eigen::Index best = best_candidate();
  const double gain = idx[mode] - idx[best];
  bool better = idx[best] < (1.0 - s[kHysteresis]) * idx[mode] && gain > s[kMargin] * floor;
  if (used[mode] < lt) better = better && idx[best] <= novelty * reference(best, noise_floor());
  if (better && now >= s[kDwell])  // a switch by the index rule
    return {static_cast<int>(best), pw, unexplained_now, alone};
  return kept(unexplained_now);
}

}  // namespace

void bind_detector(nb::module_& m) { m.def("detect_step", &detect_step); }
