#include "core/eval/metrics.h"

#include <cmath>
#include <limits>
#include <set>

#include "core/util/error.h"

namespace reef {

namespace {

Json numberOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(); }

std::string nameOf(const std::vector<std::string>& names, int label) {
  return label >= 0 && static_cast<std::size_t>(label) < names.size() ? names[static_cast<std::size_t>(label)]
                                                                      : std::to_string(label);
}

}  // namespace

ClassificationReport classificationReport(const std::vector<int>& yTrue, const std::vector<int>& yPred) {
  REEF_CHECK(!yTrue.empty(), "classification report: no samples");
  REEF_CHECK(yTrue.size() == yPred.size(), "classification report: ", yTrue.size(), " true labels but ",
             yPred.size(), " predictions");
  std::set<int> labels;
  for (std::size_t i = 0; i < yTrue.size(); ++i) {
    REEF_CHECK(yTrue[i] >= 0 && yPred[i] >= 0, "classification report: negative label at sample ", i);
    labels.insert(yTrue[i]);
    labels.insert(yPred[i]);
  }
  const int maxLabel = *labels.rbegin();
  std::vector<std::int64_t> tp(static_cast<std::size_t>(maxLabel) + 1, 0), predicted(tp), truth(tp);
  std::int64_t correct = 0;
  for (std::size_t i = 0; i < yTrue.size(); ++i) {
    ++truth[static_cast<std::size_t>(yTrue[i])];
    ++predicted[static_cast<std::size_t>(yPred[i])];
    if (yTrue[i] == yPred[i]) {
      ++tp[static_cast<std::size_t>(yTrue[i])];
      ++correct;
    }
  }
  ClassificationReport r;
  r.samples = static_cast<std::int64_t>(yTrue.size());
  r.accuracy = static_cast<double>(correct) / static_cast<double>(yTrue.size());
  double supportSum = 0;
  for (int label : labels) {
    const auto k = static_cast<std::size_t>(label);
    ClassScores s;
    s.label = label;
    s.support = truth[k];
    s.precision = predicted[k] > 0 ? static_cast<double>(tp[k]) / static_cast<double>(predicted[k]) : 0.0;
    s.recall = truth[k] > 0 ? static_cast<double>(tp[k]) / static_cast<double>(truth[k]) : 0.0;
    // sklearn 1.2: f = (1 + b^2) p r / (b^2 p + r), a zero denominator replaced by 1.
    const double denom = s.precision + s.recall;
    s.f1 = 2.0 * s.precision * s.recall / (denom == 0.0 ? 1.0 : denom);
    r.macroPrecision += s.precision;
    r.macroRecall += s.recall;
    r.macroF1 += s.f1;
    r.weightedPrecision += s.precision * static_cast<double>(s.support);
    r.weightedRecall += s.recall * static_cast<double>(s.support);
    r.weightedF1 += s.f1 * static_cast<double>(s.support);
    supportSum += static_cast<double>(s.support);
    r.perClass.push_back(s);
  }
  const double n = static_cast<double>(r.perClass.size());
  r.macroPrecision /= n;
  r.macroRecall /= n;
  r.macroF1 /= n;
  if (supportSum > 0) {
    r.weightedPrecision /= supportSum;
    r.weightedRecall /= supportSum;
    r.weightedF1 /= supportSum;
  }
  return r;
}

Json ClassificationReport::toJson(const std::vector<std::string>& classNames) const {
  Json classes = Json::array();
  for (const auto& s : perClass)
    classes.push(Json::object()
                     .set("label", s.label)
                     .set("class", nameOf(classNames, s.label))
                     .set("precision", s.precision)
                     .set("recall", s.recall)
                     .set("f1", s.f1)
                     .set("support", s.support));
  return Json::object()
      .set("samples", samples)
      .set("accuracy", accuracy)
      .set("macro", Json::object().set("precision", macroPrecision).set("recall", macroRecall).set("f1", macroF1))
      .set("weighted",
           Json::object().set("precision", weightedPrecision).set("recall", weightedRecall).set("f1", weightedF1))
      .set("classes", classes);
}

std::vector<std::vector<std::int64_t>> confusionMatrix(const std::vector<int>& yTrue, const std::vector<int>& yPred,
                                                      int numClasses) {
  REEF_CHECK(yTrue.size() == yPred.size(), "confusion matrix: ", yTrue.size(), " true labels but ", yPred.size(),
             " predictions");
  REEF_CHECK(numClasses > 0, "confusion matrix: no classes");
  std::vector<std::vector<std::int64_t>> m(static_cast<std::size_t>(numClasses),
                                           std::vector<std::int64_t>(static_cast<std::size_t>(numClasses), 0));
  for (std::size_t i = 0; i < yTrue.size(); ++i) {
    REEF_CHECK(yTrue[i] >= 0 && yTrue[i] < numClasses && yPred[i] >= 0 && yPred[i] < numClasses,
               "confusion matrix: label out of range at sample ", i);
    ++m[static_cast<std::size_t>(yTrue[i])][static_cast<std::size_t>(yPred[i])];
  }
  return m;
}

SegmentationScores segmentationScores(const std::vector<std::vector<std::int64_t>>& confusion) {
  const std::size_t k = confusion.size();
  REEF_CHECK(k > 0, "segmentation scores: empty confusion matrix");
  SegmentationScores s;
  s.truePixels.assign(k, 0);
  s.predictedPixels.assign(k, 0);
  std::int64_t diagonal = 0;
  for (std::size_t i = 0; i < k; ++i) {
    REEF_CHECK(confusion[i].size() == k, "segmentation scores: the confusion matrix is not square");
    for (std::size_t j = 0; j < k; ++j) {
      REEF_CHECK(confusion[i][j] >= 0, "segmentation scores: negative count");
      s.truePixels[i] += confusion[i][j];
      s.predictedPixels[j] += confusion[i][j];
    }
    diagonal += confusion[i][i];
    s.pixels += s.truePixels[i];
  }
  REEF_CHECK(s.pixels > 0, "segmentation scores: no labelled pixel (all ignored?)");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.iou.assign(k, nan);
  s.accuracy.assign(k, nan);
  double accSum = 0, iouSum = 0, fw = 0;
  int accN = 0, iouN = 0;
  for (std::size_t i = 0; i < k; ++i) {
    const double nii = static_cast<double>(confusion[i][i]);
    if (s.truePixels[i] > 0) {
      s.accuracy[i] = nii / static_cast<double>(s.truePixels[i]);
      accSum += s.accuracy[i];
      ++accN;
    }
    const std::int64_t uni = s.truePixels[i] + s.predictedPixels[i] - confusion[i][i];
    if (uni > 0) {
      s.iou[i] = nii / static_cast<double>(uni);
      iouSum += s.iou[i];
      ++iouN;
      fw += static_cast<double>(s.truePixels[i]) * s.iou[i];
    }
  }
  s.pixelAccuracy = static_cast<double>(diagonal) / static_cast<double>(s.pixels);
  s.meanAccuracy = accN ? accSum / accN : nan;
  s.meanIoU = iouN ? iouSum / iouN : nan;
  s.frequencyWeightedIoU = fw / static_cast<double>(s.pixels);
  return s;
}

Json SegmentationScores::toJson(const std::vector<std::string>& classNames) const {
  Json classes = Json::array();
  for (std::size_t i = 0; i < iou.size(); ++i)
    classes.push(Json::object()
                     .set("label", static_cast<int>(i))
                     .set("class", nameOf(classNames, static_cast<int>(i)))
                     .set("iou", numberOrNull(iou[i]))
                     .set("accuracy", numberOrNull(accuracy[i]))
                     .set("true_pixels", truePixels[i])
                     .set("predicted_pixels", predictedPixels[i]));
  return Json::object()
      .set("pixels", pixels)
      .set("pixel_accuracy", numberOrNull(pixelAccuracy))
      .set("mean_accuracy", numberOrNull(meanAccuracy))
      .set("mean_iou", numberOrNull(meanIoU))
      .set("frequency_weighted_iou", numberOrNull(frequencyWeightedIoU))
      .set("classes", classes);
}

MeanStd meanStd(const std::vector<double>& values) {
  MeanStd m;
  if (values.empty()) return m;
  for (double v : values) m.mean += v;
  m.mean /= static_cast<double>(values.size());
  double sq = 0;
  for (double v : values) sq += (v - m.mean) * (v - m.mean);
  m.std = std::sqrt(sq / static_cast<double>(values.size()));
  return m;
}

}  // namespace reef
