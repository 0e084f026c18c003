#include "core/train/triplet_net.h"

namespace reef {

int chooseNegative(const float* d, const std::int64_t* labels, int n, std::int64_t anchorLabel, float dap,
                   float margin, bool* semiHard) {
  int semi = -1, hard = -1, easy = -1;
  for (int j = 0; j < n; ++j) {
    if (labels[j] == anchorLabel) continue;
    const float v = d[j];
    if (v > dap && v < dap + margin) {
      if (semi < 0 || v < d[semi]) semi = j;
    } else if (v <= dap) {
      if (hard < 0 || v > d[hard]) hard = j;
    } else {
      if (easy < 0 || v < d[easy]) easy = j;
    }
  }
  if (semiHard) *semiHard = semi >= 0;
  if (semi >= 0) return semi;
  return hard >= 0 ? hard : easy;
}

}  // namespace reef
