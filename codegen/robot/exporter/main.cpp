// robot_exporter: command-line entry of the robot-layer exporter.
//
// usage: robot_exporter URDF OUTDIR JOINTS FRAMES [ARMATURE] [--lock J,VALUE]... [--frame F,PARENT,T,R]...
//   JOINTS    comma-separated joint names, left chain then right chain (1-DoF joints only)
//   FRAMES    comma-separated frame names to export placements and Jacobians of (URDF frames or
//             frames added by --frame)
//   ARMATURE  comma-separated rotor inertias [kg m^2], one per joint (default 0)
//   --lock J,VALUE   the locked joint J (not in JOINTS, 1 coordinate) held at VALUE [rad or m]
//                    instead of 0 (Pinocchio's neutral configuration)
//   --frame F,PARENT,tx,ty,tz,r00,r01,r02,r10,r11,r12,r20,r21,r22   a frame F fixed to the frame
//                    PARENT: origin t [m] and rotation R (row-major; its columns are F's axes)
//                    in PARENT's axes; added to the reduced model, so Pinocchio computes its
//                    placement and Jacobian like any other frame's
// Exit code 2 with a message naming the bad argument on any invalid input.
#include "exporter.hpp"

#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <chrono>
#include <cmath>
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
  if (argc < 5) fail("usage: robot_exporter URDF OUTDIR JOINTS FRAMES [ARMATURE] [--lock J,VALUE]... [--frame ...]...");
  std::string armature;
  std::vector<std::vector<std::string>> locks, added;
  for (int k = 5; k < argc; ++k) {
    const std::string arg = argv[k];
    if (arg == "--lock" || arg == "--frame") {
      if (k + 1 >= argc) fail(arg + " needs a value");
      const auto parts = split(argv[++k]);
      if (arg == "--lock" && parts.size() != 2) fail("--lock " + std::string(argv[k]) + ": expected JOINT,VALUE");
      if (arg == "--frame" && parts.size() != 14)
        fail("--frame " + std::string(argv[k]) + ": expected NAME,PARENT and 12 numbers (t, R row-major)");
      (arg == "--lock" ? locks : added).push_back(parts);
    } else if (k == 5) {
      armature = arg;
    } else {
      fail("unexpected argument '" + arg + "'");
    }
  }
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
  auto number = [](const std::string& what, const std::string& text) {
    try {
      size_t used = 0;
      const double v = std::stod(text, &used);
      if (used == text.size() && std::isfinite(v)) return v;
    } catch (const std::exception&) {
    }
    fail(what + ": '" + text + "' is not a finite number");
  };
  for (const auto& f : frames) {
    bool is_added = false;
    for (const auto& a : added) is_added = is_added || a[0] == f;
    if (!is_added && !full.existFrame(f)) fail("unknown frame '" + f + "' in " + urdf);
  }

  // Lock every joint that is not in the chains: at zero (neutral), or at its --lock value.
  std::vector<pinocchio::JointIndex> locked;
  for (pinocchio::JointIndex id = 1; id < static_cast<pinocchio::JointIndex>(full.njoints); ++id) {
    bool keep = false;
    for (const auto& j : joints) keep = keep || (full.names[id] == j);
    if (!keep) locked.push_back(id);
  }
  Eigen::VectorXd q_ref = pinocchio::neutral(full);
  for (const auto& lock : locks) {
    const std::string& j = lock[0];
    if (!full.existJointName(j)) fail("--lock: unknown joint '" + j + "' in " + urdf);
    const auto id = full.getJointId(j);
    for (const auto& a : joints)
      if (a == j) fail("--lock: joint '" + j + "' is in an arm chain, not locked");
    if (full.nqs[id] != 1) fail("--lock: joint '" + j + "' has nq=" + std::to_string(full.nqs[id]) + ", only 1");
    q_ref[full.idx_qs[id]] = number("--lock " + j, lock[1]);
  }
  pinocchio::Model reduced = pinocchio::buildReducedModel(full, locked, q_ref);
  for (const auto& a : added) {
    const std::string &name = a[0], &parent = a[1];
    if (reduced.existFrame(name)) fail("--frame: frame '" + name + "' exists in " + urdf + " already");
    if (!reduced.existFrame(parent)) fail("--frame " + name + ": unknown parent frame '" + parent + "' in " + urdf);
    Eigen::Vector3d t;
    Eigen::Matrix3d R;
    for (int i = 0; i < 3; ++i) t[i] = number("--frame " + name + " translation", a[2 + i]);
    for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = number("--frame " + name + " rotation", a[5 + i]);
    if (!((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-9 && R.determinant() > 0))
      fail("--frame " + name + ": the rotation is not orthonormal with det +1");
    const auto pid = reduced.getFrameId(parent);
    const pinocchio::Frame& pf = reduced.frames[pid];
    reduced.addFrame(
        pinocchio::Frame(name, pf.parentJoint, pid, pf.placement * pinocchio::SE3(R, t), pinocchio::OP_FRAME));
  }
  if (reduced.nq != static_cast<int>(joints.size()))
    fail("reduced model has nq=" + std::to_string(reduced.nq) + " but " + std::to_string(joints.size()) +
         " joints were named (a joint named twice?)");

  if (!armature.empty()) {
    const auto arm = split(armature);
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
