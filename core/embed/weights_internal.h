#pragma once
// Private helpers shared by weights.cpp and weights_pth.cpp (not installed, not for other modules).

#include <string>

#include "core/embed/weights.h"

namespace reef::detail {

// Bytes per element of a safetensors dtype name; 0 for an unknown one.
int dtypeSize(const std::string& dtype);
// One little-endian element of `dtype` at p, as float.
float readElement(const unsigned char* p, const std::string& dtype);
// Removes a "module." prefix present on every name (nn.DataParallel checkpoints).
void stripModulePrefix(StateDict& sd);

}  // namespace reef::detail
