#pragma once
// The data of a training run, read from a project: which sequences take part, their groups
// (class, cluster or the sequence itself, by mode), the train/validation split, triplet sampling
// and augmentation. LibTorch-free.
//
// Modes:
//  - "weak":      groups are the user's classes in the current clustering (clusters with a class,
//                 not junk); anchor and positive are patches of two different sequences of a class,
//                 negatives come from other classes.
//  - "clusters":  groups are the automatic clusters of the current clustering (not junk, at least
//                 two sequences), before any merge.
//  - "sequences": groups are the tracked sequences (at least two patches): anchor and positive are
//                 two patches of one sequence; random (sand / water) patches serve only as
//                 negatives.
//
// Split, by sequence AND source: within every source, the sequences are ordered by their first
// frame and the last `valFraction` of them (by count) go to validation; a sequence whose frames
// straddle the cut is dropped, so no frame of a source is seen by both sides (neighbouring tracked
// sequences overlap heavily; a split per triplet or per sequence alone leaks the same reef into both).
// Imported labelled patches (core/project/label_import.h) are split by their group instead (the
// frame index of an import source: one quadrat image, one --group-by value): the groups in a fixed
// pseudo-random order, the last `valFraction` of them to validation, so no group is on both sides.

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

#include "core/util/json.h"

namespace reef {

class Database;

struct TrainSequence {
  std::int64_t id = 0, source = 0, firstFrame = 0, lastFrame = 0;
  bool random = false;
  bool imported = false;              // from a labelled-patch import (core/project/label_import.h)
  std::vector<std::int64_t> patches;  // patch ids in ord order
  std::int64_t group = -1;            // training group (class / cluster / sequence id), -1 = negatives only
  std::int64_t cls = -1;              // the user's class (for few-shot evaluation), -1 = none
};

struct TrainData {
  std::string mode;
  std::int64_t clusteringId = 0;  // 0 in sequences mode without a clustering
  std::vector<TrainSequence> sequences;
  std::vector<int> train, val, dropped;        // indices into sequences
  std::map<std::int64_t, std::vector<int>> trainGroups, valGroups;  // group -> sequence indices
  std::vector<int> trainNegatives;             // sequences mode: random sequences of the train side
  std::unordered_map<std::int64_t, std::string> patchBytes;  // encoded patch images
  std::map<std::int64_t, std::string> classNames;             // class id -> name
  std::vector<std::string> notes;  // what the split could not use (e.g. a class with one sequence)
  Json summary() const;
};

// Reads and splits the project's data for `mode`. Throws reef::Error before any training with a
// clear message for: an unknown mode, no current clustering (weak, clusters), no classes (weak), a
// single class or cluster, too few sequences on either side of the split. A class with one sequence
// is not refused: training skips it, and `notes` says so.
TrainData loadTrainData(Database& db, const std::string& mode, double valFraction);

// Decodes a patch and resizes it to size x size (BGR CV_8UC3).
cv::Mat decodeTrainPatch(const TrainData& data, std::int64_t patchId, int size);

// The channel means and inverse stds of the classic descriptors of every patch the run read, both
// sides of the split (every cell, at most 4,000 patches in a fixed order, resized to inputSize): a
// new classic head standardises its input with them. They use no label, so the validation side's
// patches take part: on a small import (SUIM: three training images and one validation image) the
// training side alone gave a channel less than half its spread over the four, and the standardised
// start lost 3.4 points at 5 shots on other images. A constant channel keeps an inverse std of 1/1e-3.
void inputStatistics(const TrainData& data, int inputSize, int threads, std::vector<float>* mean,
                     std::vector<float>* invStd);

// A uniform double in [0, 1) from 53 bits of the generator (portable, unlike std distributions).
double uniform01(std::mt19937_64& rng);
std::size_t uniformIndex(std::mt19937_64& rng, std::size_t n);  // in [0, n)

// Augmentation of a training patch: horizontal / vertical flips (p = 0.5 each), rotation in
// [-15, 15] degrees with scale in [0.9, 1.1] (reflected border), colour jitter (brightness +-20,
// contrast and saturation x [0.8, 1.2]; skipped without colourJitter) and, with p = 0.3, a
// Gaussian blur of sigma [0.3, 1.2].
cv::Mat augmentPatch(const cv::Mat& bgr, std::mt19937_64& rng, bool colourJitter = true);

struct TrainPair {
  std::int64_t anchor = 0, positive = 0;  // patch ids
  std::int64_t group = 0;
};
// The epoch's anchor/positive pairs, balanced over the train groups (every group in turn, the
// order reshuffled each round), from a generator seeded by (seed, epoch): the same epoch always
// gets the same pairs.
std::vector<TrainPair> sampleEpochPairs(const TrainData& data, int count, std::uint64_t seed, int epoch);

struct ValTriplet {
  std::int64_t anchor = 0, positive = 0, negative = 0;  // patch ids
};
// A fixed set of validation triplets (no augmentation), balanced over the validation groups.
std::vector<ValTriplet> sampleValTriplets(const TrainData& data, int count, std::uint64_t seed);

// A generator for (seed, stream, epoch, index) (splitmix64 of the combination).
std::mt19937_64 derivedRng(std::uint64_t seed, std::uint64_t stream, std::uint64_t epoch, std::uint64_t index);

}  // namespace reef
