#pragma once
// Training as a project job (`reefsearch train`, the GUI's Pipeline > Train, simulate's loop): it
// resolves the starting model among the project's models, reads and splits the project's data
// (core/train/train_data.h), runs the algorithm of core/train/train.h with the project's
// train_runs table as its checkpoint store, stores the best epoch as a new models row, and with
// `reembed` embeds every sequence with it and re-clusters (the new clustering inherits the labels,
// core/project/cluster_service.h). Built as its own library (reef_train_service), so that only what
// trains links LibTorch's training code.
//
// Resume: a run is identified by its options, its starting weights and its data; a later call with
// the same ones continues an unfinished run from its last checkpoint (after a cancel, a crash or a
// kill), and gives the same model as an uninterrupted run. `restart` discards the unfinished run.

#include <string>

#include "core/train/train.h"

namespace reef {

class Database;
class JobContext;
class Project;

// The trainable part that fits the start when none is given: the head for a classic start, the
// last blocks for a resnet18 one; with no start named, resnet18 when ImageNet weights are there
// (--weights, or the file of `reefsearch weights fetch`), else the classic head.
std::string resolveTrainable(Database& db, const TrainOptions& o);

// What a run would do, checked before any work (the CLI and the GUI call it before starting): the
// options with the trainable part and its defaults resolved. Refuses (reef::Error) a build without
// LibTorch, bad options, a start that does not exist or does not fit, a --name already taken, and
// a project that another live process is training (see trainModel).
TrainOptions preflightTraining(Project& project, const TrainOptions& options);

// Runs (or resumes) a training run; see the file comment. Bad input is refused with reef::Error
// before any work; cancel (ctx) keeps the last checkpoint and throws reef::Cancelled. One training
// at a time per project: while it runs, meta 'training' names its process (pid, host, path, start
// time), and another process's trainModel is refused with that pid ("another process (pid N) is
// training this project since T; ..."). A lease whose process is gone, or of another host or path
// (a copy), holds nothing, so a killed run resumes.
TrainReport trainModel(Project& project, const TrainOptions& options, JobContext& ctx);

}  // namespace reef
