// robot_exporter: command-line entry of the robot-layer exporter.
//
// usage: robot_exporter URDF OUTDIR JOINTS FRAMES [ARMATURE]
//   JOINTS    comma-separated joint names, left chain then right chain (1-DoF joints only)
//   FRAMES    comma-separated frame names to export placements and Jacobians of
//   ARMATURE  comma-separated rotor inertias [kg m^2], one per joint (default 0)
// Exit code 2 with a message naming the bad argument on any invalid input.
#include "exporter.hpp"

#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace exporter {

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "robot_exporter: " << msg << std::endl;
  std::exit(2);
}

}  // namespace

SX to_casadi(const MatrixSX& m) {
  SX out = SX::zeros(m.rows(), m.cols());
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) out(i, j) = m(i, j);
  return out;
}

SX to_user_rows_cols(const MatrixSX& m, const std::vector<int>& idx) {
  const int n = static_cast<int>(idx.size());
  SX out = SX::zeros(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) out(i, j) = m(idx[i], idx[j]);
  return out;
}

SX to_user_rows(const MatrixSX& m, const std::vector<int>& idx) {
  const int n = static_cast<int>(idx.size());
  SX out = SX::zeros(n, m.cols());
  for (int i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) out(i, j) = m(idx[i], j);
  return out;
}

SX to_user_cols(const MatrixSX& m, const std::vector<int>& idx) {
  const int n = static_cast<int>(idx.size());
  SX out = SX::zeros(m.rows(), n);
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (int j = 0; j < n; ++j) out(i, j) = m(i, idx[j]);
  return out;
}

void save(const Problem& pb, const casadi::Function& f) {
  f.save(pb.outdir + "/" + f.name() + ".casadi");
  std::printf("{\"function\": \"%s\", \"instructions\": %lld}\n", f.name().c_str(),
              static_cast<long long>(f.n_instructions()));
}

}  // namespace exporter

int main(int argc, char** argv) {
  using namespace exporter;
  if (argc < 5 || argc > 6) fail("usage: robot_exporter URDF OUTDIR JOINTS FRAMES [ARMATURE]");
  const std::string urdf = argv[1];
  const auto t0 = std::chrono::steady_clock::now();

  if (!std::ifstream(urdf).good()) fail("URDF not found: " + urdf);
  pinocchio::Model full;
  try {
    pinocchio::urdf::buildModel(urdf, full);
  } catch (const std::exception& e) {
    fail("cannot parse URDF " + urdf + ": " + e.what());
  }

  const std::vector<std::string> joints = split(argv[3]);
  const std::vector<std::string> frames = split(argv[4]);
  if (joints.empty()) fail("JOINTS is empty");
  if (frames.empty()) fail("FRAMES is empty");
  for (const auto& j : joints) {
    if (!full.existJointName(j)) fail("unknown joint '" + j + "' in " + urdf);
    const auto id = full.getJointId(j);
    if (full.nqs[id] != 1 || full.nvs[id] != 1)
      fail("joint '" + j + "' has nq=" + std::to_string(full.nqs[id]) + ", only 1-DoF joints are supported");
  }
  for (const auto& f : frames)
    if (!full.existFrame(f)) fail("unknown frame '" + f + "' in " + urdf);

  // Lock every joint that is not in the chains, at zero.
  std::vector<pinocchio::JointIndex> locked;
  for (pinocchio::JointIndex id = 1; id < static_cast<pinocchio::JointIndex>(full.njoints); ++id) {
    bool keep = false;
    for (const auto& j : joints) keep = keep || (full.names[id] == j);
    if (!keep) locked.push_back(id);
  }
  const Eigen::VectorXd q_ref = pinocchio::neutral(full);
  pinocchio::Model reduced = pinocchio::buildReducedModel(full, locked, q_ref);
  if (reduced.nq != static_cast<int>(joints.size()))
    fail("reduced model has nq=" + std::to_string(reduced.nq) + " but " + std::to_string(joints.size()) +
         " joints were named (a joint named twice?)");

  if (argc == 6) {
    const auto arm = split(argv[5]);
    if (arm.size() != joints.size())
      fail("ARMATURE has " + std::to_string(arm.size()) + " values, expected " + std::to_string(joints.size()));
    for (size_t k = 0; k < joints.size(); ++k) {
      const double a = std::stod(arm[k]);
      if (!(a >= 0.0)) fail("ARMATURE[" + std::to_string(k) + "] = " + arm[k] + " must be >= 0");
      reduced.armature[reduced.idx_vs[reduced.getJointId(joints[k])]] = a;
    }
  }

  Problem pb;
  pb.model = reduced.cast<SX>();
  pb.frames = frames;
  pb.outdir = argv[2];
  const int n = reduced.nq;
  for (const auto& j : joints) pb.idx.push_back(reduced.idx_qs[reduced.getJointId(j)]);
  pb.q_user = SX::sym("q", n);
  pb.v_user = SX::sym("v", n);
  pb.q_pin = VectorSX(n);
  pb.v_pin = VectorSX(n);
  for (int k = 0; k < n; ++k) {
    pb.q_pin[pb.idx[k]] = pb.q_user(k);
    pb.v_pin[pb.idx[k]] = pb.v_user(k);
  }

  const auto t1 = std::chrono::steady_clock::now();
  export_kinematics(pb);
  const auto t2 = std::chrono::steady_clock::now();
  export_dynamics(pb);
  const auto t3 = std::chrono::steady_clock::now();
  auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  std::printf("{\"timing_ms\": {\"load\": %.3f, \"kinematics\": %.3f, \"dynamics\": %.3f}}\n", ms(t0, t1),
              ms(t1, t2), ms(t2, t3));
  return 0;
}
