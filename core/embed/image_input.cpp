#include "core/embed/image_input.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/util/error.h"
#include "core/util/fileio.h"

namespace reef {

cv::Mat readImageFile(const std::string& path) {
  REEF_CHECK(pathExists(path), path, ": no such file");
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    img.release();
  }
  REEF_CHECK(!img.empty(), path, ": cannot read or decode the image");
  return img;
}

cv::Mat decodeImage(const void* data, std::size_t size) {
  if (!data || size == 0) return {};
  try {
    const cv::Mat buf(1, static_cast<int>(size), CV_8UC1, const_cast<void*>(data));
    return cv::imdecode(buf, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    return {};
  }
}

cv::Mat resizeForDescriptor(const cv::Mat& image, cv::Size size) {
  if (image.size() == size) return image;
  REEF_CHECK(!image.empty() && size.width > 0 && size.height > 0, "resize: an empty image or target size");
  const bool shrink = image.cols > size.width || image.rows > size.height;
  cv::Mat out;
  cv::resize(image, out, size, 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

}  // namespace reef
