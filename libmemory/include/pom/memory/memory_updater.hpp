#pragma once
// Algorithm 4 (Memory Update) for one frame, including Related_Object_Update: lifting (B),
// static/dynamic split (C.3), static re-ID (Alg. 2), dynamic re-ID (Alg. 3), new objects,
// duplicate removal, relations. It proposes plain MemoryUpdate batches; the Memory (or, over
// DDS, the memory owner) applies them.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pom/memory/box_segmentation.hpp"
#include "pom/memory/dedup.hpp"
#include "pom/memory/detector.hpp"
#include "pom/memory/drift.hpp"
#include "pom/memory/dynamic_split.hpp"
#include "pom/memory/frame.hpp"
#include "pom/memory/image_encoder.hpp"
#include "pom/memory/lifting.hpp"
#include "pom/memory/memory.hpp"
#include "pom/memory/merge.hpp"
#include "pom/memory/reid.hpp"
#include "pom/memory/relations.hpp"
#include "pom/memory/state_rules.hpp"
#include "pom/memory/tracks.hpp"

namespace pom {

class ObjectStore;

//! Keyframes of the temporal memory (Appendix F's frame VQA needs the images; ours: a JPEG at a
//! fixed cadence, not every frame, so that an hour of video fits a bounded store).
struct KeyframeConfig {
  bool enabled = true;
  //! A frame becomes a keyframe when this long has passed since the last one (stamps).
  double min_interval_s = 0.5;
  int jpeg_quality = 85;  //!< 1..100 (OpenCV's IMWRITE_JPEG_QUALITY)
  //! Wider images are downscaled to this width first (the intrinsics with them); 0 = never.
  int max_width = 640;
  void validate() const;
};

struct UpdaterConfig {
  LiftingConfig lifting;
  //! Detections without a mask are segmented from depth inside their box (the SAM-2 stand-in);
  //! when false the whole box is lifted.
  bool segment_boxes = true;
  BoxSegmentationConfig segmentation;
  //! Algorithm 4's "dynamic mode": split + dynamic re-ID. Off = static memory only.
  bool dynamic_mode = true;
  SplitConfig split;
  //! Ours: an object found dynamic is also matched (Algorithm 3's gate) against objects first
  //! seen after it was last seen, and such a copy is folded into it (see step 8b).
  bool late_dynamic_reid = true;
  StaticReidConfig static_reid;
  DynamicReidConfig dynamic_reid;
  MergeConfig merge;
  DedupConfig dedup;
  //! Tentative / confirmed / absent entries and following carried objects (ours).
  TrackConfig tracks;
  //! The STATE objects start with (ours): set by the state writer (pom_vlm_state in the graph,
  //! process() in process), not by compute_reid_update, which does not own STATE.
  InitialStateConfig initial_state;
  //! Pose-drift correction against the memory's well-observed objects (ours).
  DriftConfig drift;
  bool relations_enabled = true;
  RelationConfig relations;
  //! Feature backends (Appendix A: OBJ = CLIP of the crop, DINO, CTX = CLIP of the frame).
  bool compute_features = true;
  EncoderConfig obj_encoder = EncoderConfig::builtin("builtin_color");
  EncoderConfig dino_encoder = EncoderConfig::builtin("builtin_appearance");
  EncoderConfig ctx_encoder = EncoderConfig::builtin("builtin_color");
  SpatialIndexConfig index;
  KeyframeConfig keyframes;
  //! The 2D detector in front of lifting (detector.hpp). Not used by the updater itself: the
  //! runners (pom_offline, pom_detector) read it from the same file, so one config file says
  //! how a source is detected and how its detections are turned into memory.
  DetectorConfig detector;
  //! Throws InputError naming the first bad key.
  void validate() const;
};

//! What happened to one frame (for progress lines, health and tests).
struct FrameReport {
  FrameId frame_id = -1;
  int detections = 0;
  int lifted = 0;
  int partial = 0;                      //!< of those, cut by the image border (lifted in part)
  std::map<std::string, int> rejected;  //!< reason -> detections dropped
  int static_matches = 0;
  int dynamic_matches = 0;
  int late_dynamic_matches = 0;  //!< of those, copies folded into an object found dynamic
  int carried_matches = 0;       //!< observations followed with the camera (carried objects)
  int confirmed = 0;             //!< tentative entries confirmed
  int dropped_tentative = 0;     //!< tentative entries dropped unconfirmed
  int became_absent = 0;         //!< objects whose place was seen empty often enough
  int created = 0;
  int duplicates_merged = 0;
  int newly_dynamic = 0;
  int swaps = 0;  //!< static matches vetoed because the object looks like another one (a swap)
  int revalidated = 0;
  int relation_changes = 0;
  int initial_states = 0;    //!< objects given their initial STATE (InitialStateConfig)
  int drift_anchors = 0;     //!< static matches the drift correction used (method anchors)
  SurfaceAlignment surface;  //!< the frame's alignment with the surface map (method surface)
  Pose correction;           //!< the drift correction after this frame (memory world <- pose world)
  std::uint64_t version = 0;
  std::vector<ObjectId> visible;  //!< memory ids seen in this frame (after the update)
};

class MemoryUpdater {
 public:
  //! Validates the config and builds the encoders (throws InputError).
  explicit MemoryUpdater(UpdaterConfig config);
  ~MemoryUpdater();
  const UpdaterConfig& config() const { return config_; }

  //! Algorithm 4 up to dedup for `frame` against `memory`: one reid batch (creates with
  //! placeholders, updates, dynamic marks, merges of duplicates) plus the frame record. Throws
  //! InputError on a bad frame. Not thread-safe (scratch buffers are reused).
  MemoryUpdate compute_reid_update(const FrameInput& frame, const Memory& memory,
                                   FrameReport* report = nullptr);
  //! The same from observations lifted elsewhere (the lifting node): `frame` still supplies
  //! the pose, depth and colour the split needs; its detections are not used. With drift
  //! correction on, the frame's pose and the observations' boxes are first moved into the
  //! memory's world (the frame record keeps that pose), and the frame's anchors refine the
  //! correction for the next frames: call it for the frames of one stream in order.
  MemoryUpdate compute_reid_update(const FrameInput& frame, std::vector<Observation> observations,
                                   const Memory& memory, FrameReport* report = nullptr);

  //! Steps 1–3 of Algorithm 4: lifting and crop features of every detection of `frame`. Drops
  //! are counted in `report.rejected` by reason.
  std::vector<Observation> observe(const FrameInput& frame, FrameReport& report);
  //! The frame feature (CTX) of a frame, or an empty feature when features are off.
  Feature frame_feature(const cv::Mat& rgb) const;

  //! Related_Object_Update: a relations batch for the objects whose boxes changed (`changed`),
  //! their old and new partners. Empty ops when nothing changed.
  MemoryUpdate compute_relation_update(const Memory& memory, const std::vector<ObjectId>& changed,
                                       const std::string& update_id) const;

  //! The whole of Algorithm 4 for one frame, applied to `memory` (and written to `store` in the
  //! same step when given): the reid update, the relations update, and the initial STATE of the
  //! objects it confirmed (initial_state_update). A bad frame throws InputError and changes
  //! nothing.
  FrameReport process(const FrameInput& frame, Memory& memory, ObjectStore* store = nullptr);

  //! Goes on with the keyframe cadence of a run whose last keyframe was made at `stamp` (a run
  //! resumed from its store: ObjectStore::last_keyframe_stamp), so that it makes the keyframes
  //! one uninterrupted run makes.
  void continue_keyframes_after(StampNs stamp) { last_keyframe_ = stamp; }

 private:
  //! The frame's keyframe when the cadence (config.keyframes) says it is one, else nullptr.
  std::shared_ptr<const Keyframe> make_keyframe(const FrameInput& f);

  UpdaterConfig config_;
  std::unique_ptr<ImageEncoder> obj_encoder_, dino_encoder_, ctx_encoder_;
  LiftScratch scratch_;
  DriftCorrector drift_;
  std::unique_ptr<SurfaceTracker> surface_;  //!< drift correction by method surface
  std::optional<StampNs> last_keyframe_;     //!< stamp of the last keyframe made (cadence)
};

}  // namespace pom
