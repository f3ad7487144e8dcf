// The size of a PNG or JPEG from its header alone (what the dataset reader checks before it
// lets OpenCV decode a file): the headers of files OpenCV writes, and broken ones.
#include "pom/io/image_header.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "pom/memory/errors.hpp"
#include "temp_dir.hpp"

namespace pom {
namespace {

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string error_of(const std::string& path) {
  try {
    read_image_header(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ImageHeader, ReadsTheSizeOfPngsAndJpegsOpenCvWrites) {
  test::TempDir d("image_header");
  struct Case {
    const char* name;
    cv::Mat image;
    ImageHeader::Format format;
    int bit_depth, channels;
  };
  const std::vector<Case> cases = {
      {"grey.png", cv::Mat::zeros(48, 64, CV_8UC1), ImageHeader::Format::kPng, 8, 1},
      {"depth.png", cv::Mat::zeros(30, 17, CV_16UC1), ImageHeader::Format::kPng, 16, 1},
      {"rgb.png", cv::Mat::zeros(3, 500, CV_8UC3), ImageHeader::Format::kPng, 8, 3},
      {"rgba.png", cv::Mat::zeros(7, 9, CV_8UC4), ImageHeader::Format::kPng, 8, 4},
      {"rgb.jpg", cv::Mat::zeros(480, 640, CV_8UC3), ImageHeader::Format::kJpeg, 8, 3},
      {"grey.jpg", cv::Mat::zeros(33, 65, CV_8UC1), ImageHeader::Format::kJpeg, 8, 1},
  };
  for (const Case& c : cases) {
    const std::string path = d / c.name;
    ASSERT_TRUE(cv::imwrite(path, c.image));
    const ImageHeader h = read_image_header(path);
    EXPECT_EQ(h.format, c.format) << c.name;
    EXPECT_EQ(h.width, c.image.cols) << c.name;
    EXPECT_EQ(h.height, c.image.rows) << c.name;
    EXPECT_EQ(h.bit_depth, c.bit_depth) << c.name;
    EXPECT_EQ(h.channels, c.channels) << c.name;
  }
  // A progressive JPEG (SOF2) with an Exif-sized APP segment before its frame header.
  std::vector<unsigned char> buf;
  ASSERT_TRUE(cv::imencode(".jpg", cv::Mat::zeros(20, 30, CV_8UC3), buf,
                           {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  std::string jpeg(buf.begin(), buf.end());
  const std::string app1 = std::string("\xFF\xE1\xFF\xF0", 4) + std::string(0xFFF0 - 2, 'E');
  write_bytes(d / "progressive.jpg", jpeg.substr(0, 2) + app1 + jpeg.substr(2));
  const ImageHeader p = read_image_header(d / "progressive.jpg");
  EXPECT_EQ(p.width, 30);
  EXPECT_EQ(p.height, 20);
}

TEST(ImageHeader, TruncatedOrForeignFilesAreRefusedNamingTheFile) {
  test::TempDir d("image_header_bad");
  ASSERT_TRUE(cv::imwrite(d / "a.png", cv::Mat::zeros(48, 64, CV_8UC1)));
  ASSERT_TRUE(cv::imwrite(d / "a.jpg", cv::Mat::zeros(48, 64, CV_8UC3)));
  const std::string png = read_bytes(d / "a.png"), jpg = read_bytes(d / "a.jpg");
  write_bytes(d / "short.png", png.substr(0, 20));
  write_bytes(d / "short.jpg", jpg.substr(0, 30));  // ends inside the APP0 segment
  write_bytes(d / "scan_first.jpg", std::string("\xFF\xD8\xFF\xDA\x00\x02", 6));
  write_bytes(d / "text.png", "not a png at all");
  write_bytes(d / "empty.png", "");
  ASSERT_TRUE(cv::imwrite(d / "a.bmp", cv::Mat::zeros(4, 4, CV_8UC1)));
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"short.png", "PNG header is truncated"},
      {"short.jpg", "JPEG header is truncated"},
      {"scan_first.jpg", "JPEG has no frame header (SOF) before its scan"},
      {"text.png", "neither a PNG nor a JPEG"},
      {"empty.png", "neither a PNG nor a JPEG"},
      {"a.bmp", "neither a PNG nor a JPEG"},
      {"missing.png", "the file cannot be opened"},
  };
  for (const auto& [name, why] : bad) {
    const std::string e = error_of(d / name);
    EXPECT_NE(e.find(d / name), std::string::npos) << e;
    EXPECT_NE(e.find("cannot be read as an image: " + why), std::string::npos) << name << ": " << e;
  }
}

}  // namespace
}  // namespace pom
