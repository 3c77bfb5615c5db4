// Shared declarations of the robot-layer exporter.
//
// The exporter loads a URDF, keeps the two arm chains (every other joint is locked, at zero or
// at the value --lock gives), adds the --frame frames (fixed offsets from named frames),
// casts the model to casadi::SX and writes casadi Functions whose joint order is the order of
// the chains given on the command line (left chain, then right chain), not Pinocchio's.
#pragma once

#include <pinocchio/autodiff/casadi.hpp>

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include <string>
#include <vector>

namespace exporter {

using SX = casadi::SX;
using ModelSX = pinocchio::ModelTpl<SX>;
using DataSX = pinocchio::DataTpl<SX>;
using VectorSX = Eigen::Matrix<SX, Eigen::Dynamic, 1>;
using MatrixSX = Eigen::Matrix<SX, Eigen::Dynamic, Eigen::Dynamic>;

// The symbolic model and the map from the user's joint order to Pinocchio's.
struct Problem {
  ModelSX model;
  std::vector<int> idx;       // idx[k]: Pinocchio's q/v index of the k-th user joint
  SX q_user, v_user;          // symbols, user order, size n
  VectorSX q_pin, v_pin;      // the same symbols laid out in Pinocchio's order
  std::vector<std::string> frames;
  std::string outdir;
};

// Eigen matrix of SX (Pinocchio's order) -> casadi SX with rows/cols in the user's order.
SX to_user_rows_cols(const MatrixSX& m, const std::vector<int>& idx);
SX to_user_rows(const MatrixSX& m, const std::vector<int>& idx);
SX to_user_cols(const MatrixSX& m, const std::vector<int>& idx);
SX to_casadi(const MatrixSX& m);

// Writes frame_<name>(q) -> (p, R) and jacobian_<name>(q) -> J for every frame.
void export_kinematics(const Problem& pb);
// Writes M(q), nle(q, v), g(q), C(q, v).
void export_dynamics(const Problem& pb);

// Saves f as <outdir>/<name>.casadi and prints one line of statistics.
void save(const Problem& pb, const casadi::Function& f);

}  // namespace exporter
