// Building the model joint by joint, and reading results out (build.rs compiles this file).
#include "shim.hpp"

#include <new>
#include <string>

namespace pin = pinocchio;

extern "C" {

EomgenPin *eomgen_pin_new(double gravity) {
  auto *h = new (std::nothrow) EomgenPin();
  if (h == nullptr) return nullptr;
  h->model.gravity.linear(Eigen::Vector3d(0.0, 0.0, -gravity));
  return h;
}

void eomgen_pin_free(EomgenPin *h) {
  if (h == nullptr) return;
  delete h->data;
  delete h;
}

// Adds a joint on `parent` (0: the fixed base), placed at `rotation` (row-major, joint-frame
// components to parent-frame components) and `origin` (parent frame), turning (kind 0) or
// sliding (kind 1) along the unit `axis` (joint frame), and the body it carries: `mass`, centre
// of mass `com` (body frame) and the inertia about it, `inertia` = xx, yy, zz, xy, xz, yz.
// Axis-aligned axes get Pinocchio's specialized joints (RX, RY, RZ, PX, PY, PZ), as its URDF
// parser chooses them; other axes the unaligned ones. Returns the new joint's index, or -1 for
// a bad kind or parent, or a call after `eomgen_pin_finish`.
int eomgen_pin_add_body(EomgenPin *h, int parent, const double *rotation, const double *origin,
                        int kind, const double *axis, double mass, const double *com,
                        const double *inertia) {
  if (h == nullptr || h->data != nullptr || parent < 0 || parent >= h->model.njoints) return -1;
  if (kind != 0 && kind != 1) return -1;
  Eigen::Matrix3d r;
  r << rotation[0], rotation[1], rotation[2], rotation[3], rotation[4], rotation[5],
      rotation[6], rotation[7], rotation[8];
  const pin::SE3 placement(r, Eigen::Vector3d(origin[0], origin[1], origin[2]));
  const Eigen::Vector3d a(axis[0], axis[1], axis[2]);
  const bool x = a == Eigen::Vector3d::UnitX(), y = a == Eigen::Vector3d::UnitY(),
             z = a == Eigen::Vector3d::UnitZ();
  const std::string name = "joint_" + std::to_string(h->model.njoints);
  const auto add = [&](const auto &joint) {
    return h->model.addJoint(static_cast<pin::JointIndex>(parent), joint, placement, name);
  };
  pin::JointIndex id;
  if (kind == 0) {
    id = x   ? add(pin::JointModelRX())
         : y ? add(pin::JointModelRY())
         : z ? add(pin::JointModelRZ())
             : add(pin::JointModelRevoluteUnaligned(a));
  } else {
    id = x   ? add(pin::JointModelPX())
         : y ? add(pin::JointModelPY())
         : z ? add(pin::JointModelPZ())
             : add(pin::JointModelPrismaticUnaligned(a));
  }
  Eigen::Matrix3d i;
  i << inertia[0], inertia[3], inertia[4], inertia[3], inertia[1], inertia[5], inertia[4],
      inertia[5], inertia[2];
  h->model.appendBodyToJoint(id, pin::Inertia(mass, Eigen::Vector3d(com[0], com[1], com[2]), i),
                             pin::SE3::Identity());
  return static_cast<int>(id);
}

// Ends the model: allocates Pinocchio's workspace. Returns the number of coordinates.
int eomgen_pin_finish(EomgenPin *h) {
  if (h == nullptr) return -1;
  if (h->data == nullptr) h->data = new pin::Data(h->model);
  return h->model.nv;
}

// Copies the last crba/rnea results out: the mass matrix whole (row-major, n x n, the lower
// triangle from the upper one crba fills) and rnea's torques.
void eomgen_pin_read(const EomgenPin *h, double *mass_matrix, double *tau) {
  const int n = h->model.nv;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      mass_matrix[r * n + c] = r <= c ? h->data->M(r, c) : h->data->M(c, r);
  for (int r = 0; r < n; ++r) tau[r] = h->data->tau[r];
}

}  // extern "C"
