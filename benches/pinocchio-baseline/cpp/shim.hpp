// The handle shared by the shim's files: a Pinocchio model and its workspace. Pinocchio is used
// header-only: its algorithms are instantiated in these files with the bench's flags
// (-O3 -march=native), not taken from the wheel's prebuilt library.
#pragma once

#include <pinocchio/multibody.hpp>

struct EomgenPin {
  pinocchio::Model model;
  pinocchio::Data *data = nullptr;
};
