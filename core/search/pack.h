#pragma once
// The dive pack: one self-contained file that a robot needs to run a search, and nothing else —
// the descriptor model (a ModelBlob with its weights), every exemplar's descriptor grid with its
// final fusion weight and sign, the engine's parameters (frame fit, square size, negative gain),
// the steering hold time, provenance, a format version and a SHA-256 checksum.
//
// Layout (all integers little-endian; floats IEEE-754 binary32 little-endian):
//   offset 0   8 bytes  magic "REEFPACK"
//          8   u32      format version (2 when the engine centres on the frame, else 1)
//         12   u32      flags (0)
//         16   u64      J, then J bytes of header JSON:
//                       {"format":"reefsearch-dive-pack","search":S,
//                        "engine":{"fit","size","negative_gain","centre"},"steer":{"hold_seconds"},
//                        "model":{"name","backend"},
//                        "exemplars":[{"label","weight","negative","channels","rows","cols"}...],
//                        "provenance":{...}}
//              u64      M, then M bytes: serializeModelBlob() of the model (core/embed/model_blob.h)
//              u64      D, then D bytes: the exemplar grids' floats, in header order, C x rows x cols
//              32 bytes SHA-256 of every byte before it
// parsePack() checks, in this order: the magic, the version (a newer one is refused with "written
// by a newer ReefSearch"), the declared lengths against the data (truncated / trailing bytes), the
// checksum, then the JSON, the model blob and the grids (sizes, finite values, channels equal).
// Every failure is a reef::Error naming `what`; any byte string either parses or throws (it is a
// fuzz target: tests/fuzz/fuzz_pack.cpp).

#include <cstdint>
#include <string>
#include <vector>

#include "core/embed/model_blob.h"
#include "core/search/engine.h"
#include "core/search/steer.h"
#include "core/util/json.h"

namespace reef {

// 2: the engine's centring (a pack centred on the frame's mean is written as version 2, so a
// runtime that would ignore the key and compute raw cosines refuses it); 1: raw cosine only.
constexpr std::uint32_t kPackVersion = 2;
constexpr const char* kPackMagic = "REEFPACK";

struct DivePack {
  std::string search = "default";
  ModelBlob model;
  EngineSettings engine;
  SteerOptions steer;
  std::vector<ExemplarGrid> exemplars;  // fusion weights final (rank x user weight)
  // The resnet18 arithmetic the robot should run ("auto", "fp32" or "bf16"; DiveRuntime falls back
  // to fp32, and says so, where the CPU has no bf16) and the one the exemplars were described with.
  // Packs from before precision existed read as "fp32" (what they ran); `reefsearch pack` writes
  // what --precision says (auto by default).
  std::string precision = "fp32";
  std::string exemplarPrecision = "fp32";
  Json provenance = Json::object();     // project, exemplar ids, rank rule, created_at, ...
};

std::string serializePack(const DivePack& pack);
DivePack parsePack(const std::string& bytes, const std::string& what = "dive pack");
// writeFileAtomic / readFile around the two above (reef::Error naming the path).
void writePackFile(const DivePack& pack, const std::string& path);
DivePack readPackFile(const std::string& path);

// A short JSON summary (search, model, exemplars, parameters, bytes) for `reefsearch pack --json`.
Json packSummary(const DivePack& pack);

}  // namespace reef
