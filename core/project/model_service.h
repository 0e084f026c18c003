#pragma once
// The models of a project as descriptor backends: every models row, reference (classic, resnet18
// from random init or a weights file) or trained (weights stored in models.weights), can be rebuilt
// as a ModelBlob and a DescriptorBackend. Search, evaluation, training and the dive pack use these
// three calls and nothing else to get at a model.

#include <cstdint>
#include <memory>
#include <string>

#include "core/embed/descriptor.h"
#include "core/embed/model_blob.h"

namespace reef {

class Database;

// A model's id by name; "" = the model of the current clustering. Throws reef::Error when there is
// no such model (listing the project's models) or, for "", no current clustering with a model.
std::int64_t resolveModel(Database& db, const std::string& nameOrEmpty);

// The blob of a models row:
//  - weights stored in the row (trained models): name, backend, params and those bytes;
//  - reference classic: plain classic (weights "");
//  - reference resnet18: random init from params.random_seed when params.weights is "random",
//    otherwise the weights file named in params.weights, read and checked against
//    params.weights_sha256 (the trunk's identity): a missing or different file is a reef::Error
//    that names the file and the model.
ModelBlob loadModelBlob(Database& db, std::int64_t modelId);

// createBackendFromBlob(loadModelBlob(db, modelId), runtime): threads, batchSize and mode of
// `runtime` are used, its backend and weights are ignored.
std::unique_ptr<DescriptorBackend> openModelBackend(Database& db, std::int64_t modelId, const BackendOptions& runtime);

}  // namespace reef
