#pragma once
// The one input path to the descriptors. Every image that reaches a DescriptorBackend (an image
// file, a stored patch, an exemplar crop, a frame fitted for the heatmap) is read, decoded and
// resized here, so that embedding, training, evaluation, search and the CLI see the same pixels.
// Video frames come from core/video (openVideoFile, FrameSource).

#include <opencv2/core.hpp>

#include <cstddef>
#include <string>

namespace reef {

// Decodes an image file as BGR CV_8UC3; reef::Error "<path>: no such file" or "<path>: cannot read
// or decode the image".
cv::Mat readImageFile(const std::string& path);

// Decodes encoded image bytes (a stored patch: JPEG or PNG) as BGR CV_8UC3; empty when they do not
// decode (the caller says which patch).
cv::Mat decodeImage(const void* data, std::size_t size);

// `image` at `size`: INTER_AREA when either side shrinks (no aliasing), INTER_LINEAR when both
// grow or stay; `image` itself (not a copy) when it already has that size.
cv::Mat resizeForDescriptor(const cv::Mat& image, cv::Size size);

}  // namespace reef
