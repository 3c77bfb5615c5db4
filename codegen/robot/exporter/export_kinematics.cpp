// Frame placements and frame Jacobians of the symbolic model.
//
// frame_<name>(q[n]) -> (p[3] [m], R[3x3]): the frame's placement in the base (world) frame.
// jacobian_<name>(q[n]) -> J[6xn]: LOCAL_WORLD_ALIGNED, rows [linear; angular], so
//   J qdot = [velocity of the frame origin; angular velocity], both in base axes.
#include "exporter.hpp"

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

namespace exporter {

void export_kinematics(const Problem& pb) {
  DataSX data(pb.model);
  pinocchio::computeJointJacobians(pb.model, data, pb.q_pin);
  pinocchio::updateFramePlacements(pb.model, data);
  for (const auto& name : pb.frames) {
    const auto fid = pb.model.getFrameId(name);
    const auto& oMf = data.oMf[fid];
    const SX p = to_casadi(oMf.translation());
    const SX R = to_casadi(oMf.rotation());
    save(pb, casadi::Function("frame_" + name, {pb.q_user}, {p, R}, {"q"}, {"p", "R"}));

    MatrixSX J = MatrixSX::Zero(6, pb.model.nv);
    pinocchio::getFrameJacobian(pb.model, data, fid, pinocchio::LOCAL_WORLD_ALIGNED, J);
    save(pb, casadi::Function("jacobian_" + name, {pb.q_user}, {to_user_cols(J, pb.idx)}, {"q"}, {"J"}));
  }
}

}  // namespace exporter
