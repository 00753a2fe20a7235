// aba: Pinocchio's forward dynamics (build.rs compiles this file).
#include "shim.hpp"

#include <pinocchio/algorithm/aba.hpp>

extern "C" {

// aba(q, v, tau): the accelerations, into `ddq`.
void eomgen_pin_aba(EomgenPin *h, const double *q, const double *v, const double *tau,
                    double *ddq) {
  const int n = h->model.nv;
  const Eigen::Map<const Eigen::VectorXd> qm(q, n), vm(v, n), tm(tau, n);
  pinocchio::aba(h->model, *h->data, qm, vm, tm);
  Eigen::Map<Eigen::VectorXd>(ddq, n) = h->data->ddq;
}

}  // extern "C"
