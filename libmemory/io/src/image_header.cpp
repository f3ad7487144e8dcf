#include "pom/io/image_header.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>

#include "pom/memory/errors.hpp"

namespace pom {
namespace {

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw InputError(path + ": cannot be read as an image: " + what);
}

std::uint32_t big_endian(const unsigned char* p, int bytes) {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

//! The PNG signature, then the IHDR chunk: length 13, "IHDR", width, height (4 bytes each, big
//! endian), bit depth, colour type (PNG 1.2, 11.2.2).
ImageHeader png_header(std::ifstream& in, const std::string& path) {
  std::array<unsigned char, 21> b{};  // past the 8-byte signature, up to IHDR's interlace byte
  if (!in.read(reinterpret_cast<char*>(b.data()), b.size())) {
    bad(path, "PNG header is truncated");
  }
  if (big_endian(b.data(), 4) != 13 || std::string(b.begin() + 4, b.begin() + 8) != "IHDR") {
    bad(path, "PNG does not start with an IHDR chunk");
  }
  const std::uint32_t w = big_endian(b.data() + 8, 4), h = big_endian(b.data() + 12, 4);
  // PNG allows up to 2^31 - 1 per side; anything bigger is malformed.
  if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) {
    bad(path, "PNG header gives a size of " + std::to_string(w) + "x" + std::to_string(h));
  }
  ImageHeader hd;
  hd.format = ImageHeader::Format::kPng;
  hd.width = int(w);
  hd.height = int(h);
  hd.bit_depth = b[16];
  switch (b[17]) {
    case 0:
      hd.channels = 1;
      break;
    case 4:
      hd.channels = 2;
      break;
    case 2:
    case 3:
      hd.channels = 3;
      break;
    case 6:
      hd.channels = 4;
      break;
    default:
      bad(path, "PNG header has an unknown colour type " + std::to_string(b[17]));
  }
  return hd;
}

//! Markers after SOI: FF xx [length (2 bytes, including itself) and payload], until a SOFn frame
//! header (precision, height, width, components) or the start of the scan (ITU T.81, B.2).
ImageHeader jpeg_header(std::ifstream& in, const std::string& path) {
  // APPn / COM segments before the frame header are small (Exif is at most 64 kB each); a file
  // with more than this many segments before it is not a camera image.
  constexpr int kMaxSegments = 256;
  for (int seg = 0; seg < kMaxSegments; ++seg) {
    int c = in.get();
    if (c == EOF) break;
    if (c != 0xFF) bad(path, "JPEG header is malformed (no marker where one must be)");
    while (c == 0xFF) c = in.get();  // fill bytes
    if (c == EOF) break;
    const int marker = c;
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // no length
    if (marker == 0xD9 || marker == 0xDA) {
      bad(path, "JPEG has no frame header (SOF) before its scan");
    }
    unsigned char len_bytes[2];
    if (!in.read(reinterpret_cast<char*>(len_bytes), 2)) break;
    const std::uint32_t len = big_endian(len_bytes, 2);
    if (len < 2) bad(path, "JPEG header has a segment of length " + std::to_string(len));
    // SOF0..SOF15 except DHT (C4), JPG (C8) and DAC (CC).
    const bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      unsigned char f[6];
      if (len < 8 || !in.read(reinterpret_cast<char*>(f), 6)) break;
      ImageHeader hd;
      hd.format = ImageHeader::Format::kJpeg;
      hd.bit_depth = f[0];
      hd.height = int(big_endian(f + 1, 2));
      hd.width = int(big_endian(f + 3, 2));
      hd.channels = f[5];
      // Height 0 means "defined later by a DNL marker", which OpenCV does not read either.
      if (hd.width == 0 || hd.height == 0) {
        bad(path, "JPEG frame header gives a size of " + std::to_string(hd.width) + "x" +
                      std::to_string(hd.height));
      }
      return hd;
    }
    in.seekg(std::streamoff(len) - 2, std::ios::cur);
    if (!in) break;
  }
  bad(path, "JPEG header is truncated or has no frame header (SOF)");
}

}  // namespace

ImageHeader read_image_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) bad(path, "the file cannot be opened");
  unsigned char magic[8] = {};
  in.read(reinterpret_cast<char*>(magic), 2);
  if (in && magic[0] == 0xFF && magic[1] == 0xD8) return jpeg_header(in, path);
  in.read(reinterpret_cast<char*>(magic + 2), 6);
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (in && std::equal(magic, magic + 8, kPng)) return png_header(in, path);
  bad(path, "neither a PNG nor a JPEG file (the image formats a dataset may use)");
}

}  // namespace pom
