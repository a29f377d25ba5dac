// A body's pseudo-inertia maps (model/consistency.py's _ET, _F_T and _E_PINV_T) applied by their nonzeros: J(π)
// [4 × 4] from π [10], G from a gradient block g [10], and vec(J G J) back to 10 (the log-det metric's natural
// direction H⁻¹ g = E⁺ vec(J G J)). Each map has 19–22 nonzeros of 160, so a dense 1 × 10 by 10 × 16 product
// spends most of its work on zeros; the sums run over the nonzeros in the dense product's order.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <vector>

namespace pseudo {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Mat4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
using Vec10 = Eigen::Matrix<double, 10, 1>;

// y = x M for a fixed M [rows × cols] (x a row, y flattened row-major), summed over M's rows in order for each of y's
// entries. Entries of |M| at most ``drop`` times its largest are left out: E⁺'s are NumPy pinv's rounding (1e-17
// beside entries of 0.5 and 1, which are exact).
class Map {
 public:
  Map() = default;
  Map(const RowMat& m, double drop) : rows_(static_cast<int>(m.rows())), cols_(static_cast<int>(m.cols())) {
    const double floor = drop * m.cwiseAbs().maxCoeff();
    for (int c = 0; c < cols_; ++c)
      for (int r = 0; r < rows_; ++r)
        if (std::abs(m(r, c)) > floor) entries_.push_back({r, c, m(r, c)});
  }
  int rows() const { return rows_; }
  int cols() const { return cols_; }
  template <typename X>
  void apply(const X& x, double* y) const {
    std::fill(y, y + cols_, 0.0);
    for (const Entry& e : entries_) y[e.col] += x[e.row] * e.value;
  }

 private:
  struct Entry {
    int row, col;
    double value;
  };
  int rows_ = 0, cols_ = 0;
  std::vector<Entry> entries_;
};

// the three maps of a body
class Maps {
 public:
  Maps() = default;
  Maps(const RowMat& e_t, const RowMat& f_t, const RowMat& e_pinv_t)
      : e_(e_t, 0.0), f_(f_t, 0.0), e_pinv_(e_pinv_t, 1e-12) {}
  bool sized() const {
    return e_.rows() == 10 && e_.cols() == 16 && f_.rows() == 10 && f_.cols() == 16 && e_pinv_.rows() == 16 &&
           e_pinv_.cols() == 10;
  }
  // J(π) of π = x[0..10)
  template <typename X>
  Mat4 pseudo_inertia(const X& x) const {
    Mat4 j;
    e_.apply(x, j.data());
    return j;
  }
  // H⁻¹ g = E⁺ vec(J G(g) J) at a body's J, g = x[0..10)
  template <typename X>
  Vec10 natural(const Mat4& j, const X& x) const {
    Mat4 g, jg, jgj;
    f_.apply(x, g.data());
    jg.noalias() = j * g;
    jgj.noalias() = jg * j;
    Vec10 out;
    e_pinv_.apply(jgj.data(), out.data());
    return out;
  }

 private:
  Map e_, f_, e_pinv_;
};

}  // namespace pseudo
