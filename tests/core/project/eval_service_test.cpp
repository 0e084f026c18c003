// core/project/eval_service.h, tested directly: the --model argument's forms, what a spec says of
// itself, and the backend it opens: a plain one, or a project's model (the same numbers as the
// plain backend for the classic reference model), with errors that name the project and the model.

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <string>

#include "core/project/cluster_service.h"
#include "core/project/embed_service.h"
#include "core/project/eval_service.h"
#include "core/project/label_import.h"
#include "core/project/project.h"
#include "core/util/error.h"
#include "core/util/job.h"
#include "tests/common/error_of.h"
#include "tests/common/temp_dir.h"

namespace reef {
namespace {

TEST(EvalService, ModelArgumentForms) {
  BackendOptions runtime;
  runtime.threads = 1;
  const EvalModelSpec plain = EvalModelSpec::fromModelArgument("dives/a.reef", runtime);
  EXPECT_EQ(plain.project, "dives/a.reef");
  EXPECT_EQ(plain.modelName, "");
  EXPECT_EQ(plain.backend.threads, 1);  // the runtime part is kept
  EXPECT_EQ(plain.describe(), "dives/a.reef");
  const EvalModelSpec named = EvalModelSpec::fromModelArgument("dives/a.reef:weak-head-run3", runtime);
  EXPECT_EQ(named.project, "dives/a.reef");
  EXPECT_EQ(named.modelName, "weak-head-run3");
  EXPECT_EQ(named.describe(), "dives/a.reef:weak-head-run3");
  // The name follows the last ".reef:" (a folder may be called x.reef: too).
  const EvalModelSpec nested = EvalModelSpec::fromModelArgument("x.reef:/b.reef:m", runtime);
  EXPECT_EQ(nested.project, "x.reef:/b.reef");
  EXPECT_EQ(nested.modelName, "m");
  for (const char* bad : {"model.pth", ".reef", "", "a.reefx"})
    EXPECT_NE(errorOf([&] { EvalModelSpec::fromModelArgument(bad, runtime); }).find("expected PROJECT.reef or PROJECT.reef:NAME"),
              std::string::npos)
        << bad;
  EvalModelSpec backendOnly;
  EXPECT_EQ(backendOnly.describe(), "classic");
  backendOnly.backend.backend = "resnet18";
  backendOnly.backend.weights = "random";
  EXPECT_EQ(backendOnly.describe(), "resnet18 (random)");
  backendOnly.backend.weights.clear();
  EXPECT_EQ(backendOnly.describe(), "resnet18 (default weights)");
}

TEST(EvalService, OpensAPlainBackendOrAProjectsModel) {
  TempDir tmp;
  // A small labelled project: an ImageFolder import, embedded (classic) and clustered.
  const std::string root = tmp.path + "/folder";
  ::mkdir(root.c_str(), 0755);
  for (const char* c : {"A", "B"}) {
    ::mkdir((root + "/" + c).c_str(), 0755);
    for (int i = 0; i < 4; ++i) {
      cv::Mat m(64, 64, CV_8UC3, cv::Scalar(c[0] == 'A' ? 200 : 30, 40 * i, 90));
      cv::rectangle(m, cv::Rect(8 * i, 8, 16, 16), cv::Scalar(255, 255, 255), cv::FILLED);
      cv::imwrite(root + "/" + c + "/p" + std::to_string(i) + ".png", m);
    }
  }
  const std::string path = tmp.path + "/p.reef";
  SilentJobContext ctx;
  {
    auto p = Project::create(path);
    LabelImportOptions o;
    o.imageFolder = root;
    ASSERT_EQ(importLabelledPatches(*p, o, ctx).patches, 8);
  }
  // Before any embedding the project has no model to evaluate: said, naming the project's state.
  EvalModelSpec spec = EvalModelSpec::fromModelArgument(path, BackendOptions{});
  EXPECT_NE(errorOf([&] { openEvalBackend(spec); }), "(no error)");
  {
    auto p = Project::open(path, OpenMode::ReadWrite);
    embedSequences(*p, EmbedOptions{}, ctx);
    ClusterOptions co;
    co.clusters = 2;
    clusterProject(*p, co, ctx);
  }
  auto fromProject = openEvalBackend(spec, &ctx);
  ASSERT_TRUE(fromProject);
  EXPECT_EQ(fromProject->backendName(), "classic");
  EXPECT_EQ(fromProject->modelName(), "classic-v1");
  auto plain = openEvalBackend(EvalModelSpec{});
  ASSERT_TRUE(plain);
  // The project's reference classic model is the plain classic backend: the same numbers.
  cv::Mat img(64, 64, CV_8UC3, cv::Scalar(10, 120, 220));
  cv::circle(img, {32, 32}, 12, cv::Scalar(250, 250, 250), cv::FILLED);
  const DescriptorBatch a = fromProject->describe({img}), b = plain->describe({img});
  ASSERT_EQ(a.data.size(), b.data.size());
  EXPECT_EQ(a.data, b.data);
  // A model by name: the one that exists, and one that does not (the message lists what there is).
  EXPECT_EQ(openEvalBackend(EvalModelSpec::fromModelArgument(path + ":classic-v1", BackendOptions{}))->modelName(),
            "classic-v1");
  const std::string e = errorOf([&] { openEvalBackend(EvalModelSpec::fromModelArgument(path + ":nope", BackendOptions{})); });
  EXPECT_NE(e.find("nope"), std::string::npos) << e;
  EXPECT_NE(e.find("classic-v1"), std::string::npos) << e;
  // A project that is not there is named, and nothing is created.
  const std::string gone = tmp.path + "/gone.reef";
  EXPECT_NE(errorOf([&] { openEvalBackend(EvalModelSpec::fromModelArgument(gone, BackendOptions{})); }).find(gone),
            std::string::npos);
  struct stat st {};
  EXPECT_NE(::stat(gone.c_str(), &st), 0);
}

}  // namespace
}  // namespace reef
