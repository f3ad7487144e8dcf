#pragma once
// The size of an image file from its header alone, so that a dataset's images are checked
// before OpenCV decodes them: a 500 kB PNG whose header says 16000x16000 decodes to hundreds of
// megabytes, and OpenCV 4.6 has no header-only reader (its own cap, CV_IO_MAX_IMAGE_PIXELS, is
// 2^30 pixels). The formats of the dataset layouts are read: PNG (IHDR, the first chunk) and
// JPEG (the first SOFn frame header before the scan).

#include <string>

namespace pom {

struct ImageHeader {
  enum class Format { kPng, kJpeg };
  Format format = Format::kPng;
  int width = 0, height = 0;
  int bit_depth = 0;  //!< PNG: bits per sample (8 or 16 for our images); JPEG: sample precision
  int channels = 0;  //!< PNG: from the colour type (1 grey, 2 grey+alpha, 3 RGB or palette, 4 RGBA)
};

//! Reads the header of the image file at `path`. Throws InputError "<path>: cannot be read as an
//! image: <why>" when it cannot be opened, is neither a PNG nor a JPEG, or its header is
//! truncated or malformed.
ImageHeader read_image_header(const std::string& path);

}  // namespace pom
