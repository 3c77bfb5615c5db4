// Joint-space dynamics of the symbolic model, rows and columns in the user's joint order.
//
// M(q) [kg m^2] (with armature), nle(q, v) = C(q, v) v + g(q) [N m], g(q) [N m], C(q, v) with
// Mdot - 2C skew-symmetric (Pinocchio's computeCoriolisMatrix).
#include "exporter.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace exporter {

void export_dynamics(const Problem& pb) {
  DataSX data(pb.model);

  pinocchio::crba(pb.model, data, pb.q_pin, pinocchio::Convention::WORLD);
  // crba fills the upper triangle only.
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  save(pb, casadi::Function("M", {pb.q_user}, {to_user_rows_cols(data.M, pb.idx)}, {"q"}, {"M"}));

  pinocchio::nonLinearEffects(pb.model, data, pb.q_pin, pb.v_pin);
  save(pb, casadi::Function("nle", {pb.q_user, pb.v_user}, {to_user_rows(data.nle, pb.idx)}, {"q", "v"}, {"nle"}));

  pinocchio::computeGeneralizedGravity(pb.model, data, pb.q_pin);
  save(pb, casadi::Function("g", {pb.q_user}, {to_user_rows(data.g, pb.idx)}, {"q"}, {"g"}));

  pinocchio::computeCoriolisMatrix(pb.model, data, pb.q_pin, pb.v_pin);
  save(pb, casadi::Function("C", {pb.q_user, pb.v_user}, {to_user_rows_cols(data.C, pb.idx)}, {"q", "v"}, {"C"}));
}

}  // namespace exporter
