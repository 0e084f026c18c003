// The project service that embeds sequences: model rows, stored shape and norm, resume after a
// cancel, determinism, rule conflicts and undecodable patches.

#include <gtest/gtest.h>

#include <cmath>

#include "core/embed/resnet18.h"
#include "core/project/embed_service.h"
#include "core/project/import.h"
#include "core/project/project.h"
#include "core/store/database.h"
#include "core/synth/synth.h"
#include "core/util/error.h"
#include "core/util/fileio.h"
#include "core/util/job.h"
#include "reference.h"

using namespace reef;

namespace {

// A small synthetic reef, tracked into a project once; each test copies the project file.
const std::string& trackedProject() {
  static const std::string path = [] {
    const std::string dir = test::makeTempDir("embed_service");
    SynthOptions o;
    o.frames = 30;
    o.width = 320;
    o.height = 240;
    SilentJobContext ctx;
    writeSynthDataset(o, dir + "/synth", ctx);
    auto p = Project::create(dir + "/base.reef");
    ImportOptions io;
    io.frames.targetFps = 10;
    importSource(*p, dir + "/synth/reef.avi", io, ctx);
    return dir + "/base.reef";
  }();
  return path;
}

std::unique_ptr<Project> freshCopy(const std::string& name) {
  const std::string dir = test::makeTempDir("embed_copy");
  {
    auto src = Project::open(trackedProject(), OpenMode::ReadOnly);
    src->db().exec("VACUUM INTO '" + dir + "/" + name + "'");
  }
  return Project::open(dir + "/" + name);
}

class CancelAfter : public JobContext {
 public:
  explicit CancelAfter(int after) : m_after(after) {}
  void report(std::int64_t, std::int64_t, const std::string&) override {
    if (--m_after <= 0) cancel();
  }

 private:
  int m_after;
};

EmbedOptions classicOptions() {
  EmbedOptions o;
  o.backend.backend = "classic";
  o.backend.threads = 2;
  return o;
}

}  // namespace

// The embed record (run keys, the jobs table) keeps its text through the option tables: the
// backend's record nested under "backend", the same keys in the same order; read back equal; a bad
// field is named by its key.
TEST(EmbedOptionsTable, StoredRecordRoundTripAndFieldNamedErrors) {
  const EmbedOptions d;
  EXPECT_EQ(d.toJson().dump(),
            "{\"backend\":{\"backend\":\"classic\",\"weights\":\"\",\"random_seed\":0,\"threads\":0,\"batch\":16,"
            "\"mode\":\"script\",\"precision\":\"fp32\"},\"rule\":\"mean-2\",\"rule_seed\":0,\"input_size\":128,"
            "\"commit_every\":256}");
  EmbedOptions o;
  o.backend.backend = "resnet18";
  o.backend.weights = "random";
  o.backend.randomSeed = 7;
  o.backend.batchSize = 4;
  o.rule = "random";
  o.ruleSeed = 7;
  o.inputSize = 224;
  const EmbedOptions back = EmbedOptions::table().fromJson(Json::parse(o.toJson().dump(), "record"));
  EXPECT_EQ(back.toJson().dump(), o.toJson().dump());
  EXPECT_EQ(back.backend.backend, "resnet18");
  EXPECT_EQ(back.backend.batchSize, 4);
  EXPECT_EQ(back.inputSize, 224);
  auto field = [](const EmbedOptions& e) {
    try {
      e.check();
    } catch (const OptionError& err) {
      return err.field() + " | " + err.what();
    }
    return std::string("ok");
  };
  EXPECT_EQ(field(d), "ok");
  EmbedOptions bad;
  bad.inputSize = 100;
  EXPECT_EQ(field(bad), "input_size | input_size must be a multiple of 32 in [32, 1024], got 100");
  bad = EmbedOptions();
  bad.backend.batchSize = 0;
  EXPECT_EQ(field(bad), "batch | batch must be in [1, 4096], got 0");
  bad = EmbedOptions();
  bad.backend.weights = "x.pth";
  EXPECT_EQ(field(bad), "weights | weights applies to the resnet18 backend only");
  bad = EmbedOptions();
  bad.rule = "mean-x";
  EXPECT_NE(field(bad).find("rule | rule must be a known rule: unknown sequence-embedding rule 'mean-x'"), std::string::npos)
      << field(bad);
}

TEST(EmbedService, EmbedsEverySequenceOnceWithItsModel) {
  auto p = freshCopy("a.reef");
  const std::int64_t sequences = p->db().queryInt("SELECT count(*) FROM sequences");
  ASSERT_GT(sequences, 20);
  SilentJobContext ctx;
  EmbedReport r = embedSequences(*p, classicOptions(), ctx);
  EXPECT_EQ(r.modelName, "classic-v1");
  EXPECT_TRUE(r.modelCreated);
  EXPECT_EQ(r.embedded, sequences);
  EXPECT_EQ(r.skipped, 0);
  EXPECT_EQ(r.dim, 48 * 16);
  EXPECT_GE(r.patches, sequences);
  EmbeddingMatrix m = loadEmbeddings(p->db(), r.modelId);
  ASSERT_EQ(static_cast<std::int64_t>(m.sequenceIds.size()), sequences);
  EXPECT_EQ(m.cols, 48 * 16);
  for (std::size_t i = 0; i < m.sequenceIds.size(); ++i) {
    double n = 0;
    for (std::int64_t k = 0; k < m.cols; ++k) n += std::pow(m.data[i * m.cols + k], 2);
    ASSERT_NEAR(n, 1.0, 1e-5);
  }
  // The model row records what produced them.
  auto& s = p->db().prepare("SELECT backend, params, weights FROM models WHERE id = ?");
  s.bind(1, r.modelId);
  ASSERT_TRUE(s.step());
  EXPECT_EQ(s.text(0), "classic");
  const std::string params = s.text(1);
  EXPECT_TRUE(s.isNull(2));
  s.reset();
  EXPECT_NE(params.find("\"sequence_rule\":\"mean-"), std::string::npos) << params;
  EXPECT_NE(params.find("\"input_size\":128"), std::string::npos) << params;
  EXPECT_NE(params.find("\"key\":\"classic:classic-v1\""), std::string::npos) << params;

  // Running again embeds nothing and reuses the model.
  EmbedReport again = embedSequences(*p, classicOptions(), ctx);
  EXPECT_EQ(again.embedded, 0);
  EXPECT_EQ(again.skipped, sequences);
  EXPECT_EQ(again.modelId, r.modelId);
  EXPECT_FALSE(again.modelCreated);

  // Another rule for the same model is refused; nothing changes.
  EmbedOptions other = classicOptions();
  other.rule = "random";
  try {
    embedSequences(*p, other, ctx);
    FAIL() << "expected a rule conflict";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("use rule mean-2 (one rule per model)"), std::string::npos) << e.what();
  }
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM embeddings"), sequences);
}

TEST(EmbedService, CancelKeepsFinishedChunksAndResumes) {
  auto full = freshCopy("full.reef");
  auto p = freshCopy("resume.reef");
  SilentJobContext silent;
  EmbedOptions o = classicOptions();
  o.commitEvery = 5;
  o.backend.batchSize = 4;
  EmbedReport ref = embedSequences(*full, o, silent);

  CancelAfter cancel(6);
  EXPECT_THROW(embedSequences(*p, o, cancel), Cancelled);
  const std::int64_t partial = p->db().queryInt("SELECT count(*) FROM embeddings");
  EXPECT_GT(partial, 0);
  EXPECT_LT(partial, ref.embedded);
  EXPECT_EQ(partial % 5, 0);  // whole chunks only

  EmbedReport rest = embedSequences(*p, o, silent);
  EXPECT_EQ(rest.skipped, partial);
  EXPECT_EQ(rest.embedded + partial, ref.embedded);
  EmbeddingMatrix a = loadEmbeddings(full->db(), ref.modelId), b = loadEmbeddings(p->db(), rest.modelId);
  EXPECT_EQ(a.sequenceIds, b.sequenceIds);
  EXPECT_EQ(a.data, b.data);  // deterministic, whatever the chunking and interruptions
}

TEST(EmbedService, UndecodablePatchStopsWithAClearMessage) {
  auto p = freshCopy("bad.reef");
  const std::int64_t seq = p->db().queryInt("SELECT sequence_id FROM patches ORDER BY sequence_id DESC LIMIT 1");
  p->db().exec("UPDATE patches SET image = x'00112233' WHERE sequence_id = " + std::to_string(seq));
  SilentJobContext ctx;
  EmbedOptions o = classicOptions();
  o.commitEvery = 100000;  // one chunk: nothing may be stored
  try {
    embedSequences(*p, o, ctx);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sequence " + std::to_string(seq)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not decode"), std::string::npos) << e.what();
  }
  EXPECT_EQ(p->db().queryInt("SELECT count(*) FROM embeddings"), 0);
}

TEST(EmbedService, ResNet18RandomModelAndRules) {
  if (!torchAvailable()) GTEST_SKIP() << "built without LibTorch";
  auto p = freshCopy("r18.reef");
  std::vector<std::string> notes;
  CallbackJobContext ctx({}, [&](const std::string& n) { notes.push_back(n); });
  EmbedOptions o;
  o.backend.backend = "resnet18";
  o.backend.weights = "random";
  o.backend.threads = 2;
  o.rule = "random";
  EmbedReport r = embedSequences(*p, o, ctx);
  EXPECT_EQ(r.modelName, "resnet18-random-seed0");
  EXPECT_EQ(r.dim, 512 * 16);
  EXPECT_EQ(r.patches, r.embedded);  // one patch per sequence
  EXPECT_NE(r.warning.find("RANDOMLY"), std::string::npos);
  bool warned = false;
  for (const auto& n : notes) warned = warned || n.find("RANDOMLY") != std::string::npos;
  EXPECT_TRUE(warned);
  EmbeddingMatrix m = loadEmbeddings(p->db(), r.modelId);
  EXPECT_EQ(m.cols, 8192);
  EXPECT_EQ(findModel(p->db(), "resnet18-random-seed0"), r.modelId);
}
