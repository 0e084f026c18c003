// Writes labelled evaluation data from the synthetic reef (core/synth), for `reefsearch eval`:
//   OUT/seg/images/fNNNNNN.png + OUT/seg/masks/fNNNNNN.png   every STEP-th frame, index masks
//   OUT/patches/<class>/fNNNNNN_xX_yY.png                    128x128 windows (stride 64) of those
//                                                            frames whose mask is >= 90% one class
//   OUT/seg/classes.txt                                      class names for --palette (NAME VALUE)
// Group the patches by source frame with --group-by '^[^/]+/(f[0-9]+)_'.
// Usage: make_synth_eval OUT [--frames N] [--step K] [--seed S]
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/synth/synth.h"
#include "core/util/error.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: make_synth_eval OUT [--frames N] [--step K] [--seed S]\n");
    return 2;
  }
  const std::string out = argv[1];
  reef::SynthOptions o;
  o.frames = 300;
  int step = 20;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--frames") o.frames = std::atoi(argv[i + 1]);
    else if (a == "--step") step = std::atoi(argv[i + 1]);
    else if (a == "--seed") o.seed = std::strtoull(argv[i + 1], nullptr, 10);
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  try {
    reef::SynthReef reef(o);
    fs::create_directories(out + "/seg/images");
    fs::create_directories(out + "/seg/masks");
    {
      std::string names;  // a palette of "NAME VALUE" lines for the index masks
      for (int c = 0; c < reef::kSynthClassCount; ++c) names += std::string(reef::synthClassName(c)) + " " + std::to_string(c) + "\n";
      std::FILE* f = std::fopen((out + "/seg/classes.txt").c_str(), "w");
      if (!f || std::fputs(names.c_str(), f) < 0 || std::fclose(f) != 0) throw reef::Error(out + "/seg/classes.txt: cannot write");
    }
    std::vector<int> counts(reef::kSynthClassCount, 0);
    int frames = 0;
    for (int f = 0; f < o.frames; f += step) {
      reef::SynthFrame fr = reef.frame(f);
      char name[32];
      std::snprintf(name, sizeof name, "f%06d", f);
      cv::imwrite(out + "/seg/images/" + name + ".png", fr.bgr);
      cv::imwrite(out + "/seg/masks/" + name + ".png", fr.mask);
      ++frames;
      for (int y = 0; y + 128 <= fr.bgr.rows; y += 64)
        for (int x = 0; x + 128 <= fr.bgr.cols; x += 64) {
          const cv::Rect r(x, y, 128, 128);
          for (int c = 0; c < reef::kSynthClassCount; ++c) {
            if (cv::countNonZero(fr.mask(r) == c) < 0.9 * 128 * 128) continue;
            const std::string dir = out + "/patches/" + reef::synthClassName(c);
            fs::create_directories(dir);
            cv::imwrite(dir + "/" + name + "_x" + std::to_string(x) + "_y" + std::to_string(y) + ".png",
                        fr.bgr(r));
            ++counts[static_cast<std::size_t>(c)];
          }
        }
    }
    std::printf("%s: %d frames (every %d of %d, %dx%d), patches:", out.c_str(), frames, step, o.frames, o.width,
                o.height);
    for (int c = 0; c < reef::kSynthClassCount; ++c) std::printf(" %s %d", reef::synthClassName(c), counts[c]);
    std::printf("\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
