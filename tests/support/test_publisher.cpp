// pom_test_publisher: publishes a fixed, deterministic set of samples with the ordinary typed
// API (dds_write / dds_dispose) — frames (a small one and a 640x480 one, several hundred kB
// fragmented), narrations, object entries of the keyed transient-local pom/object topic and
// one disposal — and writes what it published, serialized, into a recording (--originals), so
// that the recording round-trip test can compare recorded bytes with the originals.
//
//   pom_test_publisher --originals FILE [--readers N] [--domain N]
// Waits for N matched readers on every topic (default 1), publishes, waits for the readers'
// acknowledgements, exits 0 (1 when readers or acks are missing).

#include <iostream>
#include <thread>

#include "convert.hpp"
#include "node.hpp"
#include "pom/memory/errors.hpp"
#include "raw_dds.hpp"
#include "recording.hpp"

using namespace pom;
using namespace pom::node;

namespace {

void fill_image(pom_msgs_Image& im, std::uint32_t w, std::uint32_t h, const char* enc,
                std::uint32_t bpp, std::uint32_t seed) {
  im.width = w;
  im.height = h;
  im.encoding = dup(enc);
  im.step = w * bpp;
  im.depth_scale = 0;
  auto* d = alloc_seq(im.data, std::size_t(w) * h * bpp);
  std::uint32_t x = seed * 2654435761u + 1;
  for (std::size_t i = 0; i < std::size_t(w) * h * bpp; ++i) {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;  // xorshift: deterministic, incompressible
    d[i] = std::uint8_t(x);
  }
}

void make_frame(pom_msgs_Frame& f, std::int64_t id, std::uint32_t w, std::uint32_t h) {
  f.frame_id = id;
  f.stamp_ns = 1'000'000'000 + id * 33'333'333;
  f.intrinsics = {500.0, 500.0, w / 2.0, h / 2.0, w, h};
  f.pose = {0.1 * double(id), 0.2, 1.5, 0.0, 0.0, 0.0, 1.0};
  fill_image(f.rgb, w, h, "bgr8", 3, std::uint32_t(id) + 1);
  fill_image(f.depth, w, h, "32FC1", 4, std::uint32_t(id) + 100);
  auto* d = alloc_seq(f.detections, 2);
  for (int k = 0; k < 2; ++k) {
    d[k].category = dup(k == 0 ? "mug" : "table");
    d[k].score = 0.5 + 0.25 * k;
    d[k].x = 4 + k;
    d[k].y = 6;
    d[k].w = 10;
    d[k].h = 8;
    d[k].instance = k;
    d[k].has_mask = k == 0;
    d[k].mask.width = k == 0 ? 10 : 0;
    d[k].mask.height = k == 0 ? 8 : 0;
    auto* m = alloc_seq(d[k].mask.data, k == 0 ? 80 : 0);
    for (int i = 0; i < (k == 0 ? 80 : 0); ++i) m[i] = std::uint8_t(i % 3 == 0);
  }
}

void make_narration(pom_msgs_Narration& n, std::int64_t i) {
  n.frame_id = i;
  n.stamp_ns = 1'000'000'000 + i * 33'333'333;
  n.text = dup("#C C picks up the mug number " + std::to_string(i) + " (ünïcödé)");
  n.verb = dup(i % 2 ? "pick" : "put");
  auto* o = alloc_seq(n.objects, std::size_t(i % 3));
  for (std::int64_t k = 0; k < i % 3; ++k) o[k] = dup("object" + std::to_string(k));
}

void make_object(pom_msgs_ObjectEntry& e, std::int64_t id, std::uint64_t revision) {
  e.id = id;
  e.revision = revision;
  e.reid_revision = revision;
  e.memory_version = revision + 10;
  e.state = std::uint8_t(id % 4);
  auto* r = alloc_seq(e.related, 1);
  r[0] = {0, id + 1};
  e.fields.category = dup("cup");
  auto* v = alloc_seq(e.fields.votes, 1);
  v[0].category = dup("cup");
  v[0].votes = int(revision);
  e.fields.box = {0.0, 0.0, 0.0, 0.1 * double(id), 0.2, 0.3};
  for (pom_msgs_Feature* f : {&e.fields.obj_feat, &e.fields.dino_feat, &e.fields.ctx_feat}) {
    f->model = dup("builtin_color");
    auto* x = alloc_seq(f->values, 16);
    for (int i = 0; i < 16; ++i) x[i] = float(i) * 0.1f + float(id);
  }
  e.fields.observation_count = std::uint32_t(revision);
  e.fields.first_seen_frame = 1;
  e.fields.last_seen_frame = std::int64_t(revision);
}

}  // namespace

int main(int argc, char** argv) {
  NodeOptions args;
  args.name = "test_publisher";
  std::string originals;
  int readers = 1;
  options::OptionSet set("pom_test_publisher", "Publishes known samples (recording tests).");
  declare_common(set, args);
  set.add_cli_only("originals", originals, "where to write what was published")->required();
  set.add_cli_only("readers", readers, "matched readers to wait for");
  if (const auto code = set.parse(argc, argv)) return *code;
  use_dds_config(args);
  try {
    use_security(args);
    Participant p(args.domain);
    const TopicInfo& tf = find_topic(topics::kFrame);
    const TopicInfo& tn = find_topic(topics::kNarration);
    const TopicInfo& to = find_topic(topics::kObject);
    Topic t_frame(p, tf.descriptor, tf.name, tf.qos);
    Topic t_narr(p, tn.descriptor, tn.name, tn.qos);
    Topic t_obj(p, to.descriptor, to.name, to.qos);
    // The topics' profiles with KEEP_ALL history, so that no sample (not even a superseded
    // revision of an object) can be lost on the way and the test can expect every one.
    auto writer = [&](const Topic& t) {
      QosPtr q = make_qos(t.qos());
      dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
      return Entity(check(dds_create_writer(p.get(), t.get(), q.get(), nullptr),
                          "create writer on " + t.name()));
    };
    Entity frames = writer(t_frame), narrations = writer(t_narr), objects = writer(t_obj);
    auto write = [](const Entity& w, const void* sample) {
      check(dds_write(w.get(), sample), "write");
    };
    // Serializers of the same types (separate writers: their sertypes are what dds_write uses).
    RawWriter sf(p, tf), sn(p, tn), so(p, to);
    for (dds_entity_t w : {frames.get(), narrations.get(), objects.get()}) {
      dds_publication_matched_status_t st{};
      const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (dds_get_publication_matched_status(w, &st) == 0 && int(st.current_count) < readers) {
        if (std::chrono::steady_clock::now() > end) {
          std::cerr << "pom_test_publisher: no " << readers << " readers after 10 s\n";
          return 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    RecordingWriter out(originals, {&tf, &tn, &to}, {{"source", "pom_test_publisher"}});
    auto stamp = [] { return now_ns() / 1000; };
    auto pause = [] { std::this_thread::sleep_for(std::chrono::milliseconds(15)); };
    for (std::int64_t i = 0; i < 6; ++i) {
      {
        Msg<pom_msgs_Narration> n(&pom_msgs_Narration_desc);
        make_narration(*n, i);
        const auto b = sn.serialize(&*n);
        out.write(tn, false, stamp(), b.data(), b.size());
        write(narrations, &*n);
      }
      if (i < 3) {
        Msg<pom_msgs_Frame> f(&pom_msgs_Frame_desc);
        make_frame(*f, i, i == 1 ? 640 : 64, i == 1 ? 480 : 48);
        const auto b = sf.serialize(&*f);
        out.write(tf, false, stamp(), b.data(), b.size());
        write(frames, &*f);
      }
      {
        Msg<pom_msgs_ObjectEntry> e(&pom_msgs_ObjectEntry_desc);
        make_object(*e, 1 + i % 3, std::uint64_t(1 + i));
        const auto b = so.serialize(&*e);
        out.write(to, false, stamp(), b.data(), b.size());
        write(objects, &*e);
      }
      pause();
    }
    {
      Msg<pom_msgs_ObjectEntry> key(&pom_msgs_ObjectEntry_desc);
      make_object(*key, 2, 0);
      const auto b = so.serialize_key(&*key);
      out.write(to, true, stamp(), b.data(), b.size());
      check(dds_dispose(objects.get(), &*key), "dispose");
    }
    out.close();
    for (dds_entity_t w : {frames.get(), narrations.get(), objects.get()}) {
      if (dds_wait_for_acks(w, DDS_SECS(10)) != DDS_RETCODE_OK) {
        std::cerr << "pom_test_publisher: samples not acknowledged after 10 s\n";
        return 1;
      }
    }
    std::cout << "pom_test_publisher: published " << out.events() << " samples" << std::endl;
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "pom_test_publisher: " << e.what() << std::endl;
    return 1;
  }
}
