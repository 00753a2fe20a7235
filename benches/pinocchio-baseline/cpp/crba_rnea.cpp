// crba + rnea: what the generated J + f is timed against (build.rs compiles this file).
#include "shim.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

extern "C" {

// crba(q) (the mass matrix, its upper triangle, into Pinocchio's workspace; the default LOCAL
// convention) and rnea(q, v, 0)
// (the gravity and velocity terms, = -f) into its `tau`. The caller's `zero` is n zeros.
void eomgen_pin_crba_rnea(EomgenPin *h, const double *q, const double *v, const double *zero) {
  const int n = h->model.nv;
  const Eigen::Map<const Eigen::VectorXd> qm(q, n), vm(v, n), am(zero, n);
  pinocchio::crba(h->model, *h->data, qm);
  pinocchio::rnea(h->model, *h->data, qm, vm, am);
}

// The same with crba's WORLD convention (Pinocchio's other formulation of the algorithm: every
// composite inertia in the world frame), which the bench times beside the default LOCAL one so
// that the generated code is held to whichever is faster on the model.
void eomgen_pin_crba_world_rnea(EomgenPin *h, const double *q, const double *v,
                                const double *zero) {
  const int n = h->model.nv;
  const Eigen::Map<const Eigen::VectorXd> qm(q, n), vm(v, n), am(zero, n);
  pinocchio::crba(h->model, *h->data, qm, pinocchio::Convention::WORLD);
  pinocchio::rnea(h->model, *h->data, qm, vm, am);
}

}  // extern "C"
