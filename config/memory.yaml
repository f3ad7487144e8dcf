# POM engine configuration: every threshold and window of the memory update (Algorithm 4).
# Values are the paper's (or the authors' implementation's, where the paper gives none); each
# key names the appendix section it comes from (docs/algorithms.md follows those sections).
# Unknown keys are an error. Units: metres, pixels. Every number has a range (config/README.md
# lists them): a value outside it, NaN included, stops the program at start with the key's
# dotted name and the range ("key 'static_reid.iou_gate' must be a number in [0, 1], got -1").

lifting:                    # Appendix B (docs/algorithms.md, B)
  border_fraction: 0.06     # the authors' implementation: boxes with x1 <= 0.06 W, y1 <= 0.06 H,
                            #   x2 >= 0.94 W or y2 >= 0.94 H are cut by the border
  border_policy: partial    # drop = the paper (cut detections are dropped); partial = ours: lifted,
                            #   the faces at the cut marked unseen (they only widen the box)
  partial_min_pixels: 400   # ours: a border-cut detection needs this many mask pixels
  depth_gap: 0.15           # ours: split the points at gaps >= this (m) along the camera ray and
                            #   keep the biggest part (mask spill onto the wall); 0 = off
  occlusion_margin: 0.05    # ours: a mask pixel next to one nearer by more than this (m) is occluded
  unseen_face_fraction: 0.3 # ours: a face is unseen when this share of its points is at a cut
  face_tolerance: 0.02      # ours: points within this (m) of a face belong to it
  trim_fraction: 0.1        # B: drop the nearest and farthest 10 % of points along the camera ray
  min_points: 10            # the authors' implementation (implicit): fewer valid points
                            #   drops the detection
  min_depth: 0.05           # depth readings outside [min_depth, max_depth] are holes (sensor range)
  max_depth: 20.0
  outlier_removal: false    # ours: PCL statistical outlier removal before the trim
  outlier_mean_k: 16
  outlier_stddev: 2.0
  pixel_stride: 1           # 1 = every mask pixel

segmentation:               # B: built-in stand-in for SAM-2 when a detection has a box but no mask
  enabled: true
  pixel_stride: 2
  plane_distance: 0.02      # RANSAC support-plane inlier distance
  plane_max_iterations: 200
  min_plane_fraction: 0.15  # remove a plane only if it holds this share of the box's points
  cluster_tolerance: 0.04   # Euclidean clustering distance
  min_cluster_points: 30

dynamic_mode: true          # Algorithm 4: split + dynamic re-ID (false = static memory)
up_axis: z                  # world up: z (default), y (habitat), with an optional sign: -y

split:                      # C.3 (docs/algorithms.md, C.3)
  method: depth             # depth (the authors' implementation's test, fixed) | visual (paper)
                            #   | depth_and_visual | off
  depth_tolerance: 0.05     # ours: margin for depth noise (the authors' implementation has none)
  depth_samples: 9          # 1 = box centre only (the authors' implementation);
                            #   9 = centre + 8 half-way points
  see_through_fraction: 0.5 # dynamic when this share of valid samples sees past the object
  min_depth: 0.1            # ours: an object must be in front of the camera to be tested
  max_depth: 8.0            # objects farther away are not tested
  visual_threshold: 0.45    # C.3: Visual(crop where it should be, stored) < 0.45 => dynamic
  min_crop_pixels: 256
  visual_when_undecided: true  # ours: where depth sees only the support (a thin object or its
                            #   absence), the visual test decides
  revalidate: true          # ours: D objects seen again at their old place return to static
  late_dynamic_reid: true   # ours: an object found dynamic, or already in D, absorbs a copy first
                            #   seen after it (step 8b)

static_reid:                # Algorithm 2 as in the authors' implementation
  iou_gate: 0.2             # IoU > 0.2, or
  ios_gate: 0.2             # MaxIoS > 0.2 with the same category
  swap_veto: true           # ours: undo a static match whose visual score is below the dynamic
                            #   gate when another object of the category looks like the observation
  swap_margin: 0.2          #   by at least the dynamic gate and this much more (a swap)
  swap_min_observations: 3  #   both objects seen at least this often

dynamic_reid:               # Algorithm 3
  visual_gate: 0.45         # Visual >= 0.45 (the authors' implementation: non-strict)
  volsim_gate: 0.7          # VolSim >= 0.7
  require_known_category: true  # ours: the object was detected with this category before

visual:                     # C.1: Visual = 0.15 sigmoid(20 (cos_clip - 0.925)) + 0.85 cos_dino
  clip_weight: 0.15
  dino_weight: 0.85
  clip_sigmoid_center: 0.925
  clip_sigmoid_slope: 20.0

merge:                      # C: moving averages
  averaging: window         # window (paper: windows 10 / 2) | fixed (the authors'
                            #   implementation: rates 0.2 / 1.0)
  static_window: 10
  dynamic_window: 2
  static_rate: 0.2
  dynamic_rate: 1.0
  reset_box_on_move: true   # ours: after a dynamic re-ID the box restarts at the new place

tracks:                     # ours (docs/algorithms.md, Tracks): track life and carried objects
  confirm_observations: 3   # a new object is tentative until seen 3 times (1 = the paper)
  confirm_window_s: 2.0     # ... within 2 s of its first observation, else it is dropped
  follow_carried: true      # objects moving with the camera are followed frame to frame
  carry_max_gap_s: 0.7      # only objects seen this recently are followed
  carry_gate_m: 0.12        # centre gate: max(carry_gate_m, carry_gate_size x box diagonal)
  carry_gate_size: 0.5
  carry_volsim_gate: 0.5    # a hand hides part of a carried object
  absent_after_frames: 3    # place seen empty in 3 frames -> absent (0 = never)

state:                      # ours: the STATE objects start with, before any narration (the
                            #   paper: all `normal`); set by the state writer (pom_offline,
                            #   pom_vlm_state --engine) once an object is confirmed
  starts_closed: [fridge, refrigerator, freezer, microwave, oven, dishwasher, washing machine]

drift_correction:           # ours (docs/algorithms.md, Drift): the frame poses are refined
  enabled: true             # false = the paper: poses used as given
  method: surface           # surface: each frame's depth aligned with a map of the room's
                            #   surfaces (point-to-plane ICP); anchors: a Kalman filter on x, y,
                            #   z and yaw against the memory's objects (its keys follow `surface`)
  surface:
    voxel_m: 0.04           # map resolution
    stride_px: 8            # aligned depth samples, every 8 pixels
    map_stride_px: 4        # samples added to the map, every 4 pixels
    map_min_move_m: 0.05    # a frame is added to the map after the camera moved 5 cm
    map_min_turn_deg: 3.0   #   or turned 3 degrees since the last one added
    min_depth_m: 0.2        # depth used, m
    max_depth_m: 5.0
    iterations: 10          # Gauss-Newton steps per frame at most
    gate_m: 0.15            # pairing gate of the first step, shrinking to min_gate_m
    min_gate_m: 0.03
    max_normal_deg: 35.0    # frame and map normals further apart do not pair
    huber_m: 0.01           # robust weight beyond this residual
    point_sigma_m: 0.01     # noise of one residual
    prior_sigma_m: 0.02     # prior on the change per frame (holds what the view cannot measure)
    prior_sigma_deg: 1.0
    min_constraint: 50      # a direction is measured when constrained like 50 samples facing it
    max_movable_m: 0.8      # lifted objects with a smaller box diagonal are left out (they move)
    min_inliers: 200        # fewer pairs within min_gate_m at the end: the alignment is not used
    min_inlier_fraction: 0.3
    deadband_m: 0.002       # smaller changes are not applied: poses that do not drift stay exact
    deadband_deg: 0.05
    max_voxels: 1048576     # map size limit (about 60 MB)
  drift_m_per_sqrt_s: 0.005 # drift of the pose source, sigma after 1 s (process noise)
  drift_deg_per_sqrt_s: 0.08
  anchor_sigma_m: 0.03      # noise of one anchor (whole view vs the memory's box centre)
  min_anchors: 2            # anchors a frame needs to correct
  anchor_min_observations: 5  # an anchor's box averages at least this many observations
  max_residual: 0.3         # anchors further off than this (m) are a move or a wrong match
  restart_sigma_m: 0.3      # uncertainty when starting against a non-empty memory (a restart)
  restart_sigma_deg: 5.0

dedup:                      # duplicate removal (union-find, as in the authors' implementation)
  iou_gate: 0.2
  ios_gate: 0.2

relations:                  # A (docs/algorithms.md, Relations)
  enabled: true
  contact_tolerance: 0.05   # |bottom of A - top of B| <= 5 cm

features:                   # A: OBJ / DINO / CTX features; builtin_* need no download
  enabled: true
  obj:  {type: builtin_color}     # CLIP slot; {type: onnx, model: clip_visual.onnx} for a real one
  dino: {type: builtin_appearance}  # DINOv2 slot (builtin_texture: the gradient descriptor alone)
  ctx:  {type: builtin_color}     # frame feature (CLIP slot)

detector:                   # ours (docs/algorithms.md, Detectors): what turns a frame into detections
  type: auto                # auto (oracle when the source carries detections, else geometry)
                            #   | oracle | geometry | onnx; pom_offline --detector, pom_detector
                            #   --detector override it
  geometry:                 # class-agnostic objects from depth alone: supports out, clusters in
    pixel_stride: 4         # sample every 4th pixel (19,200 samples at 640x480)
    plane_distance: 0.02    # RANSAC inlier distance (objects thinner than this are not seen)
    plane_max_iterations: 100
    plane_fit_stride: 8     # RANSAC draws from every 8th sample, inliers counted on all
    min_plane_fraction: 0.06      # a plane holds this share of the samples still in play
    min_plane_share_of_all: 0.02  # ... and this share of all samples
    max_planes: 10          # supports removed at most (floor, walls, tops, shelves)
    max_plane_attempts: 12
    support_side_fraction: 0.8    # side rule: this share of what is near it on the camera side
    support_band: 0.5       # ... counting points within 0.5 m of the plane
    support_min_evidence: 0.05    # ... and at least 5 % of its inliers' count there
    support_min_extent: 0.9       # a plane wider than this is a support
    plane_min_component: 0.05     # a plane keeps the connected pieces with 5 % of its inliers
    support_max_tilt_deg: 15.0    # horizontal (to up_axis) with things on it: a support
    wall_min_rise: 0.1      # vertical and rising 0.1 m above the camera: a wall
    cluster_tolerance: 0.04 # Euclidean clustering distance
    min_cluster_points: 12
    max_range: 4.0          # clusters farther than this (median depth) are dropped
    min_size: 0.05          # largest 3D extent of an object at least ...
    max_size: 2.0           # ... and at most (larger: structure)
    min_mask_pixels: 150
    min_fill: 0.3           # the mask covers this share of its box at least
    category: object        # one class for all (docs/algorithms.md, Detectors)
                            # up_axis: the top-level up_axis unless set here (none: unknown)
  onnx:                     # docs/models.md: YOLO-World / YOLOv8-seg exports
    model: ""
    vocabulary: ""          # one class name per line, the model's class order
    layout: yolo            # yolo (boxes + class scores) | yolo_seg (+ mask coefficients, prototypes)
    input_width: 640
    input_height: 640
    score_threshold: 0.25
    nms_iou: 0.45
    mask_threshold: 0.5
    max_detections: 100

index:
  cell_size: 0.5            # spatial hash grid cell (candidate generation, frustum culling)

keyframes:                  # the temporal memory (docs/tools.md): reid stores a JPEG of a frame
  enabled: true
  min_interval_s: 0.5       # when this long has passed since the last keyframe
  jpeg_quality: 85          # 1..100
  max_width: 640            # px; wider frames are scaled down (0 = never)
