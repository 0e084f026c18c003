#pragma once
// The metrics of the paper's two tables, as plain arithmetic on labels.
//
// Classification (Table "Classification evaluation"): exactly scikit-learn's
// classification_report(y_true, y_pred, output_dict=True) with zero_division=0 (the value sklearn
// 1.2 also uses, with a warning, for its default "warn"):
//  - the labels are the sorted union of the labels in y_true and y_pred (a class that is neither
//    true nor predicted is not in the report and not in the macro average);
//  - per label: precision = tp / (tp + fp), recall = tp / (tp + fn), F1 = 2 p r / (p + r); a 0/0
//    gives 0; support = tp + fn;
//  - accuracy = correct / all; macro = unweighted mean over the labels; weighted = mean weighted by
//    support (0 when all supports are 0).
//
// Segmentation (Table "Segmentation evaluation": "Mean Acc, Mean IoU, Weighted IoU"): the FCN paper's
// definitions (Long, Shelhamer, Darrell 2015, section 5) on the confusion matrix n_ij (pixels of true
// class i predicted as j, ignored pixels excluded), t_i = sum_j n_ij:
//    pixel accuracy  sum_i n_ii / sum_i t_i
//    mean accuracy   (1/n_cl) sum_i n_ii / t_i
//    mean IoU        (1/n_cl) sum_i n_ii / (t_i + sum_j n_ji - n_ii)
//    f.w. IoU        (sum_k t_k)^-1 sum_i t_i n_ii / (t_i + sum_j n_ji - n_ii)
// with FCN's reference code's handling of absent classes (np.nanmean): the mean accuracy averages
// over the classes with t_i > 0, the mean IoU over the classes that are true or predicted somewhere.

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/json.h"

namespace reef {

struct ClassScores {
  int label = 0;
  double precision = 0, recall = 0, f1 = 0;
  std::int64_t support = 0;
};

struct ClassificationReport {
  std::vector<ClassScores> perClass;  // one per label of the report, ascending label
  double accuracy = 0;
  double macroPrecision = 0, macroRecall = 0, macroF1 = 0;
  double weightedPrecision = 0, weightedRecall = 0, weightedF1 = 0;
  std::int64_t samples = 0;
  Json toJson(const std::vector<std::string>& classNames = {}) const;
};

// sklearn.metrics.classification_report(yTrue, yPred, output_dict=True, zero_division=0).
// Labels are non-negative ints; the vectors must be non-empty and of one length (reef::Error).
ClassificationReport classificationReport(const std::vector<int>& yTrue, const std::vector<int>& yPred);

// confusion[t][p] += 1 for each pair (numClasses x numClasses; labels outside [0, numClasses) throw).
std::vector<std::vector<std::int64_t>> confusionMatrix(const std::vector<int>& yTrue, const std::vector<int>& yPred,
                                                      int numClasses);

struct SegmentationScores {
  double pixelAccuracy = 0, meanAccuracy = 0, meanIoU = 0, frequencyWeightedIoU = 0;
  // Per class: IoU and accuracy (recall); NaN where undefined (class neither true nor predicted /
  // never true). Serialised as null.
  std::vector<double> iou, accuracy;
  std::vector<std::int64_t> truePixels, predictedPixels;
  std::int64_t pixels = 0;  // counted (not ignored) pixels
  Json toJson(const std::vector<std::string>& classNames = {}) const;
};

// The FCN metrics of a K x K confusion matrix (rows = truth, columns = prediction). Throws when it
// is not square or counts no pixel.
SegmentationScores segmentationScores(const std::vector<std::vector<std::int64_t>>& confusion);

// Mean and spread of a series (population standard deviation, numpy's default ddof = 0).
struct MeanStd {
  double mean = 0, std = 0;
};
MeanStd meanStd(const std::vector<double>& values);

}  // namespace reef
