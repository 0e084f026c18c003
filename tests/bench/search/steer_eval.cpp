// steer_eval: the paper's field-trial comparison on the synthetic reef — informed rolling (the
// similarity heatmap's region sums) against random rolling, by the fraction of recorded images that
// show the target class — with the closed-loop model of core/search/steer_sim.h. Also reports the
// two bounds: never rolling (level) and a perfect similarity operator (oracle: the true mask).
//
// Each trial is one 80 s dive segment (40 recordings every 2 s) on its own stretch of seabed; the
// random policy is run with several seeds per trial. Exemplars: `--exemplars` squares of 128 world
// px of the target class, from a part of the world far from every trial path. Deterministic: the
// same arguments give the same numbers on every machine.
//
// usage: steer_eval [--trials N] [--random-seeds K] [--target C] [--exemplars E] [--hold S]
//                   [--coverage F] [--backend classic|resnet18] [--threads T] [--fit F] [--centre frame|none] [--json]

#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "core/embed/descriptor.h"
#include "core/search/engine.h"
#include "core/search/exemplars.h"
#include "core/testbed/steer_sim.h"
#include "core/synth/synth.h"
#include "core/util/json.h"
#include "tests/bench/search/bench_args.h"

using namespace reef;

int main(int argc, char** argv) {
  int trials = 20, randomSeeds = 5, exemplars = 3, threads = 1;
  SteerSimOptions o;
  std::string backendName = "classic";
  bool json = false;
  FitMode fit = FitMode::Letterbox;
  Centre centre = Centre::Frame;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&] { return bench::nextArg(argc, argv, i); };
    if (a == "--trials") trials = std::atoi(next().c_str());
    else if (a == "--random-seeds") randomSeeds = std::atoi(next().c_str());
    else if (a == "--target") o.targetClass = std::atoi(next().c_str());
    else if (a == "--exemplars") exemplars = std::atoi(next().c_str());
    else if (a == "--hold") o.holdSeconds = std::atof(next().c_str());
    else if (a == "--coverage") o.coverage = std::atof(next().c_str());
    else if (a == "--backend") backendName = next();
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--fit") fit = parseFitMode(next());
    else if (a == "--centre") centre = parseCentre(next());
    else if (a == "--json") json = true;
    else {
      std::fprintf(stderr,
                   "usage: steer_eval [--trials N] [--random-seeds K] [--target C] [--exemplars E] [--hold S] "
                   "[--coverage F] [--backend classic|resnet18] [--threads T] [--fit letterbox|crop|squash] "
                   "[--centre frame|none] [--json]\n");
      return 2;
    }
  }
  BackendOptions bo;
  bo.backend = backendName;
  bo.weights = backendName == "resnet18" ? "random" : "";
  bo.threads = threads;
  bo.batchSize = 1;
  std::shared_ptr<DescriptorBackend> backend = createBackend(bo);
  std::vector<ExemplarInput> in;
  const auto imgs = targetExemplars(o, exemplars, 128, -20000, 20000);
  for (int k = 0; k < exemplars; ++k)
    in.push_back({imgs[static_cast<std::size_t>(k)], rankWeight("inverse", k + 1, exemplars), false,
                  "target " + std::to_string(k + 1)});
  EngineSettings es;
  es.fit = fit;
  es.centre = centre;
  SearchEngine engine(backend, describeExemplars(*backend, in), es);

  struct Sum {
    long hits = 0, recorded = 0, runs = 0, rolls = 0;
    double coverage = 0;
    std::vector<double> perTrial;  // hits per 40
  };
  Sum sums[4];
  const SteerPolicy policies[4] = {SteerPolicy::Informed, SteerPolicy::Random, SteerPolicy::Level, SteerPolicy::Oracle};
  Json trialsJson = Json::array();
  for (int t = 0; t < trials; ++t) {
    SteerSimOptions ot = o;
    ot.startX = 2600.0 * t + 500;
    ot.startY = 1000.0 * (t % 3);
    const SteerSimWorld world(ot);
    Json tj = Json::object();
    tj.set("start", Json::array().push(ot.startX).push(ot.startY));
    for (int p = 0; p < 4; ++p) {
      const int seeds = policies[p] == SteerPolicy::Random ? randomSeeds : 1;
      double trialHits = 0;
      for (int s = 0; s < seeds; ++s) {
        SteerSimResult r = simulateSteering(policies[p], ot, &engine, static_cast<std::uint64_t>(1000 * t + s), &world);
        sums[p].hits += r.hits;
        sums[p].recorded += r.recorded;
        sums[p].rolls += r.rolls;
        sums[p].coverage += r.meanCoverage;
        sums[p].runs += 1;
        trialHits += r.hits;
      }
      sums[p].perTrial.push_back(trialHits / seeds);
      tj.set(steerPolicyName(policies[p]), trialHits / seeds);
    }
    trialsJson.push(tj);
    if (!json)
      std::fprintf(stderr, "trial %d/%d: informed %.0f, random %.1f, level %.0f, oracle %.0f (of %d)\n", t + 1, trials,
                   sums[0].perTrial.back(), sums[1].perTrial.back(), sums[2].perTrial.back(), sums[3].perTrial.back(),
                   o.recordings);
  }
  Json out = Json::object();
  out.set("options", o.toJson()).set("trials", trials).set("random_seeds", randomSeeds);
  out.set("backend", backend->modelName()).set("exemplars", exemplars).set("fit", fitModeName(fit)).set("centre", centreName(centre));
  out.set("target", synthClassName(o.targetClass));
  Json pol = Json::object();
  for (int p = 0; p < 4; ++p) {
    double mean = 0, var = 0;
    for (double v : sums[p].perTrial) mean += v;
    mean /= std::max<std::size_t>(1, sums[p].perTrial.size());
    for (double v : sums[p].perTrial) var += (v - mean) * (v - mean);
    const double sd = sums[p].perTrial.size() > 1 ? std::sqrt(var / (sums[p].perTrial.size() - 1)) : 0;
    Json pj = Json::object();
    pj.set("hits", static_cast<std::int64_t>(sums[p].hits)).set("recorded", static_cast<std::int64_t>(sums[p].recorded));
    pj.set("fraction", sums[p].recorded ? static_cast<double>(sums[p].hits) / sums[p].recorded : 0.0);
    pj.set("per_40_mean", mean * 40.0 / o.recordings).set("per_40_sd", sd * 40.0 / o.recordings);
    pj.set("mean_coverage", sums[p].coverage / std::max<long>(1, sums[p].runs));
    pj.set("rolls_per_run", static_cast<double>(sums[p].rolls) / std::max<long>(1, sums[p].runs));
    pol.set(steerPolicyName(policies[p]), pj);
  }
  out.set("policies", pol).set("per_trial", trialsJson);
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("target %s, %d trials x %d recordings (random: %d seeds each), backend %s, %d exemplars, hold %.0f s, "
                "coverage >= %.2f, fit %s, centre %s\n\n| policy | recordings showing the target | per 40 (mean +- sd over trials) | "
                "mean target coverage | rolls per run |\n|---|---|---|---|---|\n",
                synthClassName(o.targetClass), trials, o.recordings, randomSeeds, backend->modelName().c_str(),
                exemplars, o.holdSeconds, o.coverage, fitModeName(fit), centreName(centre));
    for (int p = 0; p < 4; ++p) {
      const Json& pj = pol[steerPolicyName(policies[p])];
      std::printf("| %s | %lld / %lld (%.3f) | %.1f +- %.1f | %.3f | %.1f |\n", steerPolicyName(policies[p]),
                  static_cast<long long>(pj["hits"].asInt()), static_cast<long long>(pj["recorded"].asInt()),
                  pj["fraction"].asDouble(), pj["per_40_mean"].asDouble(), pj["per_40_sd"].asDouble(),
                  pj["mean_coverage"].asDouble(), pj["rolls_per_run"].asDouble());
    }
  }
  return 0;
}
