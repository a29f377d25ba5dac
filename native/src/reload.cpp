// Two stages of a stack reload on the compiled core (controllers.learning.Learner.next_stage), which the compiled
// realtime step takes: the metric's root (BankLaw.metric_roots, model.consistency.metric_roots) and λ_max by power
// iteration (learning._largest_eigenvalue). Same maths and order as the Python functions, which stay the reference.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace nb = nanobind;

namespace {

using Vec = Eigen::VectorXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using CVecRef = Eigen::Ref<const Vec>;
using CRowRef = Eigen::Ref<const RowMat>;
using RowRef = Eigen::Ref<RowMat>;
using Mat10 = Eigen::Matrix<double, 10, 10>;
using Mat4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
using Row16 = Eigen::Matrix<double, 1, 16>;

// A root S of the slot's metric Γ (S Sᵀ = Γ) into ``half`` and its pseudo-inverse S⁺ into ``inverse`` [p × p]: √γ
// on the diagonal (0 in both where γ = 0) from ``gamma`` [p]; with ``gains`` γ_b [bodies] (the log-det metric;
// none without it) on body b's inertial block a root of γ_b H_b(θ̂)⁻¹: its Cholesky factor, or where one live
// block's factorisation fails (at the edge of positive definiteness) every block's symmetric root. H_b⁻¹'s column
// i is natural_direction's answer to e_i: E⁺ vec(J G_i J), from consistency's _ET, _F_T and _E_PINV_T.
// False on a size or a value not finite.
bool metric_roots(CVecRef theta, CVecRef gamma, CVecRef gains, CRowRef e_t, CRowRef f_t, CRowRef e_pinv_t,
                  RowRef half, RowRef inverse) {
  const Eigen::Index p = gamma.size(), nb = gains.size();
  if (theta.size() != p || half.rows() != p || half.cols() != p || inverse.rows() != p || inverse.cols() != p ||
      10 * nb > p || e_t.rows() != 10 || e_t.cols() != 16 || f_t.rows() != 10 || f_t.cols() != 16 ||
      e_pinv_t.rows() != 16 || e_pinv_t.cols() != 10 || !theta.allFinite() || !gamma.allFinite() ||
      !gains.allFinite())
    return false;
  half.setZero();
  inverse.setZero();
  for (Eigen::Index k = 0; k < p; ++k) {
    const double root = std::sqrt(gamma[k]);
    half(k, k) = root;
    inverse(k, k) = gamma[k] > 0.0 ? 1.0 / root : 0.0;
  }
  std::vector<Mat10> blocks(nb), roots(nb, Mat10::Zero()), inverses(nb, Mat10::Zero());
  for (Eigen::Index b = 0; b < nb; ++b) {
    Mat4 j, g, jgj;
    Eigen::Map<Row16>(j.data()) = theta.segment(10 * b, 10).transpose() * e_t;
    Mat10 h;
    for (int i = 0; i < 10; ++i) {
      Eigen::Map<Row16>(g.data()) = f_t.row(i);
      jgj.noalias() = j * g * j;
      h.col(i) = (Eigen::Map<const Row16>(jgj.data()) * e_pinv_t).transpose();
    }
    h *= gains[b];
    blocks[b] = 0.5 * (h + h.transpose());
  }
  bool factored = true;
  for (Eigen::Index b = 0; b < nb && factored; ++b) {
    if (!(gains[b] > 0.0)) continue;
    const Eigen::LLT<Mat10> llt(blocks[b]);
    factored = llt.info() == Eigen::Success;
    if (!factored) break;
    roots[b] = llt.matrixL();
    inverses[b] = llt.matrixL().solve(Mat10::Identity());  // S⁺ of the triangular block
  }
  if (!factored)
    for (Eigen::Index b = 0; b < nb; ++b) {
      const Eigen::SelfAdjointEigenSolver<Mat10> eig(blocks[b]);
      const Eigen::Matrix<double, 10, 1> value = eig.eigenvalues().cwiseMax(0.0);
      Eigen::Matrix<double, 10, 1> root = value.cwiseSqrt(), inv;
      for (int i = 0; i < 10; ++i) inv[i] = value[i] > 0.0 ? 1.0 / root[i] : 0.0;
      roots[b] = eig.eigenvectors() * root.asDiagonal() * eig.eigenvectors().transpose();
      inverses[b] = eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
    }
  for (Eigen::Index b = 0; b < nb; ++b) {
    half.block(10 * b, 10 * b, 10, 10) = roots[b];
    inverse.block(10 * b, 10 * b, 10, 10) = inverses[b];
  }
  return half.allFinite() && inverse.allFinite();
}

// λ_max of the PSD ``gram`` by power iteration from its heaviest column: at most ``iterations`` products, stopped
// once the Rayleigh quotient rises by less than ``tolerance`` of itself (learning._largest_eigenvalue); NaN on a
// matrix not square or not finite.
double largest_eigenvalue(CRowRef gram, int iterations, double tolerance) {
  if (gram.rows() != gram.cols() || gram.rows() == 0 || !gram.allFinite())
    return std::numeric_limits<double>::quiet_NaN();
  Eigen::Index column = 0;
  for (Eigen::Index i = 1; i < gram.rows(); ++i)  // np.argmax: the first of equals
    if (gram(i, i) > gram(column, column)) column = i;
  double top = gram(column, column);
  Vec vector = gram.col(column), image(gram.rows());
  for (int k = 0; k < iterations; ++k) {
    const double norm = vector.norm();
    if (!(norm > 0.0)) break;
    vector /= norm;
    image.noalias() = gram * vector;
    const double quotient = vector.dot(image);
    const bool converged = quotient - top <= tolerance * quotient;
    top = std::max(top, quotient);
    vector = image;
    if (converged) break;
  }
  return top;
}

}  // namespace

void bind_reload(nb::module_& m) {
  m.def("metric_roots", &metric_roots);
  m.def("largest_eigenvalue", &largest_eigenvalue);
}
