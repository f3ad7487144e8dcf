// A second lifting implementation written only against the IDL (pom.h and Cyclone's C API; no
// libmemory): for each frame it takes the detections the frame carries, back-projects the mask
// pixels with valid depth, keeps the points between the 10th and 90th percentile of depth, and
// publishes their world box on pom/observations, without features. Used by
// swap_lifting_node_test to show that a node can be replaced by anything that speaks the IDL.
#include <dds/dds.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "pom.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

char* dup(const char* s) { return dds_string_dup(s ? s : ""); }

void lift(const pom_msgs_Frame& f, pom_msgs_Observations& out) {
  out.frame_id = f.frame_id;
  out.stamp_ns = f.stamp_ns;
  out.ctx_feat.model = dup("");
  const std::uint32_t n = f.detections._length;
  out.items._buffer =
      static_cast<pom_msgs_Observation*>(dds_alloc(sizeof(pom_msgs_Observation) * (n + 1)));
  std::memset(out.items._buffer, 0, sizeof(pom_msgs_Observation) * (n + 1));
  out.items._release = true;
  out.rejected._release = true;
  const int W = int(f.intrinsics.width), H = int(f.intrinsics.height);
  // Depth as the IDL allows it: 16UC1 with its scale (what sources send) or 32FC1 metres.
  const std::size_t npx = std::size_t(W) * H;
  const bool u16 = std::strcmp(f.depth.encoding, "16UC1") == 0 && f.depth.depth_scale > 0 &&
                   f.depth.data._length == npx * 2;
  const bool f32 = std::strcmp(f.depth.encoding, "32FC1") == 0 && f.depth.data._length == npx * 4;
  if (!u16 && !f32) return;
  const auto depth_at = [&](std::size_t i) {
    if (f32) return double(reinterpret_cast<const float*>(f.depth.data._buffer)[i]);
    return double(reinterpret_cast<const std::uint16_t*>(f.depth.data._buffer)[i]) /
           f.depth.depth_scale;
  };
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const pom_msgs_Detection& d = f.detections._buffer[i];
    // The engine's border rule, so that the two implementations see the same objects.
    if (d.x <= 0.06 * W || d.y <= 0.06 * H || d.x + d.w >= 0.94 * W || d.y + d.h >= 0.94 * H)
      continue;
    std::vector<std::array<double, 4>> pts;  // x, y, z (world), depth
    for (int r = 0; r < d.h; ++r) {
      for (int c = 0; c < d.w; ++c) {
        if (d.has_mask && !d.mask.data._buffer[std::size_t(r) * d.w + c]) continue;
        const int u = d.x + c, v = d.y + r;
        if (u < 0 || v < 0 || u >= W || v >= H) continue;
        const double z = depth_at(std::size_t(v) * W + u);
        if (!(z > 0.05 && z < 20)) continue;
        const double xc = (u - f.intrinsics.cx) * z / f.intrinsics.fx;
        const double yc = (v - f.intrinsics.cy) * z / f.intrinsics.fy;
        const double* R = f.pose.r;
        pts.push_back({R[0] * xc + R[1] * yc + R[2] * z + f.pose.tx,
                       R[3] * xc + R[4] * yc + R[5] * z + f.pose.ty,
                       R[6] * xc + R[7] * yc + R[8] * z + f.pose.tz, z});
      }
    }
    if (pts.size() < 10) continue;
    std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a[3] < b[3]; });
    const std::size_t lo = pts.size() / 10, hi = pts.size() - pts.size() / 10;
    pom_msgs_Observation& o = out.items._buffer[k++];
    o.detection = int(i);
    o.category = dup(d.category);
    o.score = d.score;
    o.x = d.x;
    o.y = d.y;
    o.w = d.w;
    o.h = d.h;
    o.box = {1e9, 1e9, 1e9, -1e9, -1e9, -1e9};
    for (std::size_t p = lo; p < hi; ++p) {
      o.box.min_x = std::min(o.box.min_x, pts[p][0]);
      o.box.max_x = std::max(o.box.max_x, pts[p][0]);
      o.box.min_y = std::min(o.box.min_y, pts[p][1]);
      o.box.max_y = std::max(o.box.max_y, pts[p][1]);
      o.box.min_z = std::min(o.box.min_z, pts[p][2]);
      o.box.max_z = std::max(o.box.max_z, pts[p][2]);
    }
    o.obj_feat.model = dup("");
    o.dino_feat.model = dup("");
    o.points = int(hi - lo);
  }
  out.items._length = out.items._maximum = k;
}

}  // namespace

int main(int argc, char** argv) {
  const int domain = argc > 1 ? std::atoi(argv[1]) : 0;
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  const dds_entity_t pp = dds_create_participant(domain, nullptr, nullptr);
  if (pp < 0) return 1;
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_resource_limits(q, 256, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  const dds_entity_t tf = dds_create_topic(pp, &pom_msgs_Frame_desc, "pom/frame", q, nullptr);
  const dds_entity_t to =
      dds_create_topic(pp, &pom_msgs_Observations_desc, "pom/observations", q, nullptr);
  const dds_entity_t rf = dds_create_reader(pp, tf, q, nullptr);
  const dds_entity_t wo = dds_create_writer(pp, to, q, nullptr);
  dds_delete_qos(q);
  while (!g_stop) {
    void* buf[4] = {nullptr};
    dds_sample_info_t info[4];
    const int n = dds_take(rf, buf, info, 4, 4);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      pom_msgs_Observations out;
      std::memset(&out, 0, sizeof out);
      lift(*static_cast<const pom_msgs_Frame*>(buf[i]), out);
      dds_write(wo, &out);
      dds_sample_free(&out, &pom_msgs_Observations_desc, DDS_FREE_CONTENTS);
    }
    if (n > 0) dds_return_loan(rf, buf, n);
    dds_sleepfor(DDS_MSECS(2));
  }
  dds_delete(pp);
  return 0;
}
