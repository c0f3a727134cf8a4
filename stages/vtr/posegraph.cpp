#include "posegraph.hpp"

#include <cholmod.h>

#include <Eigen/Dense>

#include <chrono>
#include <cmath>

namespace sgflow::vtr {

namespace {

// Residual of one constraint and its Jacobians with respect to the two poses (SE(2), angle wrapped).
void linearize(const Pose2& a, const Pose2& b, const Constraint& c, Eigen::Vector3d& e, Eigen::Matrix3d& ja, Eigen::Matrix3d& jb) {
  const double ca = std::cos(a.theta), sa = std::sin(a.theta);
  const Eigen::Matrix2d ra_t = (Eigen::Matrix2d() << ca, sa, -sa, ca).finished();  // R_a^T
  const double cz = std::cos(c.relative.theta), sz = std::sin(c.relative.theta);
  const Eigen::Matrix2d rz_t = (Eigen::Matrix2d() << cz, sz, -sz, cz).finished();
  const Eigen::Vector2d dt(b.x - a.x, b.y - a.y);
  const Eigen::Vector2d tz(c.relative.x, c.relative.y);
  e.head<2>() = rz_t * (ra_t * dt - tz);
  e[2] = wrap_angle(b.theta - a.theta - c.relative.theta);
  const Eigen::Matrix2d dra_t = (Eigen::Matrix2d() << -sa, ca, -ca, -sa).finished();  // d(R_a^T)/dtheta
  ja.setZero();
  jb.setZero();
  ja.block<2, 2>(0, 0) = -rz_t * ra_t;
  ja.block<2, 1>(0, 2) = rz_t * dra_t * dt;
  ja(2, 2) = -1;
  jb.block<2, 2>(0, 0) = rz_t * ra_t;
  jb(2, 2) = 1;
}

double total_error(const std::vector<Pose2>& poses, const std::vector<Constraint>& constraints) {
  double sum = 0;
  for (const auto& c : constraints) {
    Eigen::Vector3d e;
    Eigen::Matrix3d ja, jb;
    linearize(poses[c.from], poses[c.to], c, e, ja, jb);
    sum += c.info_xy * e.head<2>().squaredNorm() + c.info_theta * e[2] * e[2];
  }
  return sum;
}

struct Cholmod {
  cholmod_common common;
  Cholmod() { cholmod_start(&common); }
  ~Cholmod() { cholmod_finish(&common); }
};

}  // namespace

OptimizeReport optimize(std::vector<Pose2>& poses, const std::vector<Constraint>& constraints, int max_iterations) {
  OptimizeReport report;
  const int n = static_cast<int>(poses.size());
  for (const auto& c : constraints) {
    if (c.from < 0 || c.to < 0 || c.from >= n || c.to >= n || c.from == c.to) {
      report.ok = false;
      report.error = "constraint " + std::to_string(c.from) + " -> " + std::to_string(c.to) + " names no pair of poses";
      return report;
    }
  }
  report.initial_error = report.final_error = total_error(poses, constraints);
  if (n < 2 || constraints.empty()) return report;
  Cholmod cm;
  const auto started = std::chrono::steady_clock::now();
  const std::size_t dim = 3 * static_cast<std::size_t>(n);
  for (int iter = 0; iter < max_iterations; ++iter) {
    // H in triplet form (upper triangle, stype = 1) and the gradient b.
    std::vector<Eigen::Vector3d> b(n, Eigen::Vector3d::Zero());
    cholmod_triplet* t = cholmod_allocate_triplet(dim, dim, 9 * (3 * constraints.size() + 1) + 3, 1, CHOLMOD_REAL, &cm.common);
    auto* ti = static_cast<int*>(t->i);
    auto* tj = static_cast<int*>(t->j);
    auto* tx = static_cast<double*>(t->x);
    auto add_block = [&](int bi, int bj, const Eigen::Matrix3d& m) {
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
          const int gi = 3 * bi + r, gj = 3 * bj + c;
          if (gi > gj) continue;  // upper triangle
          ti[t->nnz] = gi;
          tj[t->nnz] = gj;
          tx[t->nnz] = m(r, c);
          ++t->nnz;
        }
      }
    };
    for (const auto& c : constraints) {
      Eigen::Vector3d e;
      Eigen::Matrix3d ja, jb;
      linearize(poses[c.from], poses[c.to], c, e, ja, jb);
      const Eigen::Matrix3d omega = Eigen::Vector3d(c.info_xy, c.info_xy, c.info_theta).asDiagonal();
      const int i = std::min(c.from, c.to), j = std::max(c.from, c.to);
      const Eigen::Matrix3d& ji = c.from < c.to ? ja : jb;
      const Eigen::Matrix3d& jj = c.from < c.to ? jb : ja;
      add_block(i, i, ji.transpose() * omega * ji);
      add_block(j, j, jj.transpose() * omega * jj);
      add_block(i, j, ji.transpose() * omega * jj);
      b[i] += ji.transpose() * omega * e;
      b[j] += jj.transpose() * omega * e;
    }
    add_block(0, 0, Eigen::Matrix3d::Identity() * 1e8);  // the first pose anchors the map
    cholmod_sparse* h = cholmod_triplet_to_sparse(t, t->nnz, &cm.common);
    cholmod_free_triplet(&t, &cm.common);
    cholmod_dense* rhs = cholmod_zeros(dim, 1, CHOLMOD_REAL, &cm.common);
    auto* rx = static_cast<double*>(rhs->x);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) rx[3 * i + k] = -b[i][k];
    }
    cholmod_factor* l = cholmod_analyze(h, &cm.common);
    cholmod_factorize(h, l, &cm.common);
    const bool positive = cm.common.status == CHOLMOD_OK;
    cholmod_dense* dx = positive ? cholmod_solve(CHOLMOD_A, l, rhs, &cm.common) : nullptr;
    double step = 0;
    if (dx != nullptr) {
      const auto* d = static_cast<const double*>(dx->x);
      for (int i = 0; i < n; ++i) {
        poses[i].x += d[3 * i];
        poses[i].y += d[3 * i + 1];
        poses[i].theta = wrap_angle(poses[i].theta + d[3 * i + 2]);
        step = std::max({step, std::abs(d[3 * i]), std::abs(d[3 * i + 1]), std::abs(d[3 * i + 2])});
      }
      cholmod_free_dense(&dx, &cm.common);
    }
    cholmod_free_factor(&l, &cm.common);
    cholmod_free_dense(&rhs, &cm.common);
    cholmod_free_sparse(&h, &cm.common);
    report.iterations = iter + 1;
    if (!positive) {
      report.ok = false;
      report.error = "the pose graph's normal equations are not positive definite (a pose without constraints?)";
      break;
    }
    if (step < 1e-6) break;
  }
  report.final_error = total_error(poses, constraints);
  report.solve_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  return report;
}

}  // namespace sgflow::vtr
