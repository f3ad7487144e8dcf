#include "pom/io/dataset_writer.hpp"

#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>

namespace pom {

namespace fs = std::filesystem;

DatasetWriter::DatasetWriter(const std::string& dir, const Intrinsics& K, int png_compression)
    : dir_(dir) {
  if (png_compression >= 0) png_params_ = {cv::IMWRITE_PNG_COMPRESSION, png_compression};
  for (const char* sub : {"rgb", "depth", "masks"}) fs::create_directories(fs::path(dir) / sub);
  rgb_txt_.open(fs::path(dir) / "rgb.txt");
  depth_txt_.open(fs::path(dir) / "depth.txt");
  poses_.open(fs::path(dir) / "poses.txt");
  dets_.open(fs::path(dir) / "detections.jsonl");
  std::ofstream intr(fs::path(dir) / "intrinsics.yaml");
  if (!rgb_txt_ || !depth_txt_ || !poses_ || !dets_ || !intr) {
    throw std::runtime_error("cannot write dataset files in " + dir);
  }
  intr << std::setprecision(17) << "# POM dataset intrinsics (pinhole, pixel centres at integers)\n"
       << "fx: " << K.fx << "\nfy: " << K.fy << "\ncx: " << K.cx << "\ncy: " << K.cy
       << "\nwidth: " << K.width << "\nheight: " << K.height << "\ndepth_scale: 1000.0\n";
  rgb_txt_ << "# timestamp filename\n";
  depth_txt_ << "# timestamp filename\n";
  poses_ << "# timestamp tx ty tz qx qy qz qw (camera to world)\n";
}

void DatasetWriter::write(const FrameInput& f, const std::vector<int>* instances) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld", static_cast<long long>(f.frame_id));
  std::ostringstream ts;
  ts << std::fixed << std::setprecision(9) << double(f.stamp) * 1e-9;
  const std::string rgb_rel = std::string("rgb/") + name + ".png";
  const std::string depth_rel = std::string("depth/") + name + ".png";
  cv::Mat depth_mm;
  f.depth.convertTo(depth_mm, CV_16UC1, 1000.0);
  if (!cv::imwrite((fs::path(dir_) / rgb_rel).string(), f.rgb, png_params_) ||
      !cv::imwrite((fs::path(dir_) / depth_rel).string(), depth_mm, png_params_)) {
    throw std::runtime_error("cannot write images of frame " + std::string(name) + " in " + dir_);
  }
  rgb_txt_ << ts.str() << " " << rgb_rel << "\n";
  depth_txt_ << ts.str() << " " << depth_rel << "\n";
  const Eigen::Quaterniond q = f.pose.quaternion();
  poses_ << ts.str() << std::setprecision(17) << " " << f.pose.t.x() << " " << f.pose.t.y() << " "
         << f.pose.t.z() << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
  dets_ << "{\"frame\": " << f.frame_id << ", \"detections\": [";
  for (std::size_t i = 0; i < f.detections.size(); ++i) {
    const Detection& d = f.detections[i];
    char mask_name[64];  // "masks/" + a frame name (< 32) + "_" + index + ".png"
    std::snprintf(mask_name, sizeof mask_name, "masks/%s_%02zu.png", name, i);
    const cv::Mat mask =
        full_size_mask(d.mask, d.box, cv::Size(f.intrinsics.width, f.intrinsics.height));
    if (!cv::imwrite((fs::path(dir_) / mask_name).string(), mask, png_params_)) {
      throw std::runtime_error("cannot write " + std::string(mask_name) + " in " + dir_);
    }
    dets_ << (i ? ", " : "") << "{\"category\": \"" << d.category << "\", \"score\": " << d.score
          << ", \"box\": [" << d.box.x << ", " << d.box.y << ", " << d.box.width << ", "
          << d.box.height << "], \"mask\": \"" << mask_name << "\"";
    if (instances) dets_ << ", \"instance\": " << instances->at(i);
    dets_ << "}";
  }
  dets_ << "]}\n";
}

void DatasetWriter::close() {
  for (std::ofstream* s : {&rgb_txt_, &depth_txt_, &poses_, &dets_}) {
    s->flush();
    if (!*s) throw std::runtime_error("writing the index files in " + dir_ + " failed");
    s->close();
  }
}

void write_dataset(const std::string& dir, const Intrinsics& K,
                   const std::vector<FrameInput>& frames) {
  DatasetWriter writer(dir, K);
  for (const FrameInput& f : frames) writer.write(f);
  writer.close();
}

}  // namespace pom
