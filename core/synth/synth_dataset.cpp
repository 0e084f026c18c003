// writeSynthDataset: the synthetic reef as files (video, masks, camera, classes, options).

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <sstream>
#include <system_error>

#include "core/synth/synth.h"
#include "core/util/error.h"
#include "core/util/fileio.h"

namespace reef {
namespace {

namespace fs = std::filesystem;

// Shortest decimal form that reads back as the same double.
std::string formatDouble(double v) {
  char buf[40];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string optionsJson(const SynthOptions& o) {
  Json classes = Json::array();
  for (int id = 0; id < kSynthClassCount; ++id) classes.push(synthClassName(id));
  return o.toJson().set("classes", classes).dump(2) + "\n";
}

std::string classesCsv() {
  std::ostringstream s;
  s << "id,name,b,g,r\n";
  for (int id = 0; id < kSynthClassCount; ++id) {
    cv::Scalar c = synthClassColor(id);
    s << id << ',' << synthClassName(id) << ',' << static_cast<int>(c[0]) << ','
      << static_cast<int>(c[1]) << ',' << static_cast<int>(c[2]) << '\n';
  }
  return s.str();
}

// Removes what a failed or cancelled run wrote; never throws.
struct Cleanup {
  fs::path root, masks;
  bool createdRoot = false, createdMasks = false;
  std::vector<fs::path> files;

  void run() noexcept {
    std::error_code ec;
    for (const auto& f : files) fs::remove(f, ec);
    if (createdMasks) fs::remove(masks, ec);  // only when empty
    if (createdRoot) fs::remove(root, ec);
  }
};

}  // namespace

void writeSynthDataset(const SynthOptions& options, const std::string& dir, JobContext& ctx) {
  options.check();
  REEF_CHECK(!dir.empty(), "synth data set: empty folder name");
  Cleanup cleanup;
  cleanup.root = fs::path(dir);
  cleanup.masks = cleanup.root / "masks";
  std::error_code ec;
  if (!fs::exists(cleanup.root, ec)) {
    fs::create_directories(cleanup.root, ec);
    if (ec) REEF_FAIL(dir, ": cannot create folder (", ec.message(), ")");
    cleanup.createdRoot = true;
  } else if (!fs::is_directory(cleanup.root, ec)) {
    REEF_FAIL(dir, ": exists and is not a folder");
  }
  cv::VideoWriter writer;
  try {
    const std::string masksDir = cleanup.masks.string();
    if (!fs::exists(cleanup.masks, ec)) {
      fs::create_directory(cleanup.masks, ec);
      if (ec) REEF_FAIL(masksDir, ": cannot create folder (", ec.message(), ")");
      cleanup.createdMasks = true;
    } else {
      REEF_CHECK(fs::is_directory(cleanup.masks, ec), masksDir, ": exists and is not a folder");
      // Masks of an earlier, longer data set would be mistaken for frames of this one.
      static const std::regex maskName("[0-9]{6}\\.png");
      for (const auto& entry : fs::directory_iterator(cleanup.masks)) {
        if (entry.is_regular_file() && std::regex_match(entry.path().filename().string(), maskName))
          fs::remove(entry.path());
      }
    }

    SynthReef reef(options);
    const std::string video = (cleanup.root / "reef.avi").string();
    const int fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    const cv::Size size(options.width, options.height);
    cleanup.files.push_back(video);
    // OpenCV's own MJPEG writer first (no FFmpeg needed), then whatever backend is there.
    if (!writer.open(video, cv::CAP_OPENCV_MJPEG, fourcc, options.fps, size, true))
      writer.open(video, cv::CAP_ANY, fourcc, options.fps, size, true);
    REEF_CHECK(writer.isOpened(), video, ": cannot open for writing (MJPG video)");

    std::ostringstream camera;
    camera << "frame,h00,h01,h02,h10,h11,h12,h20,h21,h22\n";
    char name[32];
    for (int i = 0; i < options.frames; ++i) {
      ctx.checkCancelled();
      SynthFrame f = reef.frame(i);
      writer.write(f.bgr);
      std::snprintf(name, sizeof name, "%06d.png", i);
      const fs::path maskPath = cleanup.masks / name;
      cleanup.files.push_back(maskPath);
      REEF_CHECK(cv::imwrite(maskPath.string(), f.mask), maskPath.string(), ": cannot write mask");
      camera << i;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) camera << ',' << formatDouble(f.worldToFrame(r, c));
      camera << '\n';
      ctx.report(i + 1, options.frames, "rendering");
    }
    writer.release();
    ctx.checkCancelled();
    const struct {
      const char* name;
      std::string text;
    } tables[] = {{"camera.csv", camera.str()},
                  {"classes.csv", classesCsv()},
                  {"options.json", optionsJson(options)}};
    for (const auto& t : tables) {
      fs::path p = cleanup.root / t.name;
      cleanup.files.push_back(p);
      writeFileAtomic(p.string(), t.text);
    }
  } catch (const cv::Exception& e) {
    writer.release();
    cleanup.run();
    REEF_FAIL(dir, ": ", e.what());
  } catch (const fs::filesystem_error& e) {
    writer.release();
    cleanup.run();
    REEF_FAIL(dir, ": ", e.what());
  } catch (...) {
    writer.release();
    cleanup.run();
    throw;
  }
}

}  // namespace reef
