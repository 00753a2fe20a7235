// crba + rnea: what the generated J + f is timed against (build.rs compiles this file).
#include "shim.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

extern "C" {

// crba(q) (the mass matrix, its upper triangle, into Pinocchio's workspace) and rnea(q, v, 0)
// (the gravity and velocity terms, = -f) into its `tau`. The caller's `zero` is n zeros.
void eomgen_pin_crba_rnea(EomgenPin *h, const double *q, const double *v, const double *zero) {
  const int n = h->model.nv;
  const Eigen::Map<const Eigen::VectorXd> qm(q, n), vm(v, n), am(zero, n);
  pinocchio::crba(h->model, *h->data, qm);
  pinocchio::rnea(h->model, *h->data, qm, vm, am);
}

}  // extern "C"
