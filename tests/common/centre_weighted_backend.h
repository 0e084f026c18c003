#pragma once
// The classic backend as a centre-weighted model reports it (core/embed/descriptor.h, centreSigma),
// for tests of the code that applies the weighting: its describe() is the plain classic grid.

#include <string>
#include <vector>

#include "core/embed/classic.h"
#include "core/embed/descriptor.h"

namespace reef::test {

class CentreWeightedClassic : public DescriptorBackend {
 public:
  explicit CentreWeightedClassic(double sigma = 0.375) : m_sigma(sigma) {}
  std::string backendName() const override { return "classic"; }
  std::string modelName() const override { return "centred"; }
  Json params() const override { return Json::object(); }
  int channels() const override { return m_inner.channels(); }
  double centreSigma() const override { return m_sigma; }
  DescriptorBatch describe(const std::vector<cv::Mat>& images) override { return m_inner.describe(images); }

 private:
  double m_sigma;
  ClassicBackend m_inner{ClassicOptions{1}};
};

}  // namespace reef::test
