#pragma once
// A lifted detection of the current frame: the "new object" N of Algorithms 2–4.

#include <opencv2/core.hpp>
#include <string>

#include "pom/memory/aabb.hpp"
#include "pom/memory/feature.hpp"

namespace pom {

struct Observation {
  int detection = -1;  //!< index into the frame's detections
  std::string category;
  double score = 1.0;
  cv::Rect box2d;
  Aabb box;          //!< lifted world box
  Feature obj_feat;  //!< of the unpadded crop (the authors' implementation)
  Feature dino_feat;
  Feature ctx_feat;  //!< of the whole frame
  int points = 0;    //!< points kept by the trim
  //! Faces of `box` the view did not bound (cut by the image border or an occluder): the object
  //! reaches at least that far there. Merges widen the memory's box on these faces instead of
  //! averaging them (ours; docs/algorithms.md, B).
  BoxFaces unseen_faces = kNoFaces;
};

}  // namespace pom
