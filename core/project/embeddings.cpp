// Reading stored embeddings (no image decoding here: clustering reads them without OpenCV's image
// codecs, so that `reefsearch cluster` stays a light program; see app/CMakeLists.txt).

#include <cmath>
#include <cstring>

#include "core/project/embed_service.h"
#include "core/store/database.h"
#include "core/util/error.h"

namespace reef {

std::int64_t findModel(Database& db, const std::string& name) {
  auto& s = db.prepare("SELECT id FROM models WHERE name = ?");
  s.bind(1, name);
  std::int64_t id = s.step() ? s.int64(0) : 0;
  s.reset();
  return id;
}

EmbeddingMatrix loadEmbeddings(Database& db, std::int64_t modelId, const std::vector<std::int64_t>* only) {
  EmbeddingMatrix m;
  m.modelId = modelId;
  auto take = [&](Statement& s) {
    const std::int64_t rows = s.int64(1), cols = s.int64(2);
    std::vector<unsigned char> blob = s.blob(3);
    REEF_CHECK(rows == 1 && cols > 0 && blob.size() == static_cast<std::size_t>(cols) * sizeof(float),
               "embedding of sequence ", s.int64(0), " (model ", modelId, ") is damaged: ", rows, " x ", cols, ", ",
               blob.size(), " bytes");
    REEF_CHECK(m.cols == 0 || m.cols == cols, "model ", modelId, " has embeddings of different lengths");
    m.cols = cols;
    m.sequenceIds.push_back(s.int64(0));
    const std::size_t off = m.data.size();
    m.data.resize(off + static_cast<std::size_t>(cols));
    std::memcpy(m.data.data() + off, blob.data(), blob.size());
    for (std::size_t j = off; j < m.data.size(); ++j)
      REEF_CHECK(std::isfinite(m.data[j]), "the embedding of sequence ", s.int64(0), " (model ", modelId,
                 ") holds a NaN or infinite value");
  };
  if (!only) {
    auto& s = db.prepare("SELECT sequence_id, rows, cols, data FROM embeddings WHERE model_id = ? ORDER BY sequence_id");
    s.bind(1, modelId);
    while (s.step()) take(s);
    s.reset();
  } else {
    auto& s = db.prepare("SELECT sequence_id, rows, cols, data FROM embeddings WHERE model_id = ? AND sequence_id = ?");
    for (auto id : *only) {
      s.bind(1, modelId).bind(2, id);
      if (s.step()) take(s);
      s.reset();
    }
  }
  return m;
}

}  // namespace reef
