#pragma once
// The visual prompt of the VLM association (Appendix D): an id marker at the projected centre of
// each candidate object on the frame image, so that the VLM can answer with an id. The marker is
// the authors' (`plot_visible_object_ids`): a filled dark-red circle of radius 12 with the id in
// white at (col - 8, row + 2). Plain OpenCV; the chat requests are in pom::actions.

#include <opencv2/core.hpp>
#include <vector>

#include "pom/memory/camera.hpp"
#include "pom/memory/memory.hpp"

namespace pom {

struct IdMarker {
  ObjectId id = -1;
  double u = 0;  //!< column of the projected box centre, px
  double v = 0;  //!< row, px
};

struct IdMarkerStyle {
  int radius = 12;                 //!< the authors' circle radius, px
  cv::Scalar fill{0, 0, 139};      //!< dark red (BGR)
  cv::Scalar text{255, 255, 255};  //!< white
  int text_dx = -8, text_dy = 2;   //!< text origin relative to the centre, px
  int font = 0;                    //!< cv::FONT_HERSHEY_SIMPLEX
  double font_scale = 0.5;         //!< the id fits in the circle up to 2 digits
  int thickness = 1;
};

//! The markers of `ids` whose box centre projects into the image of camera `K` at `pose` (in
//! front of it); the others cannot be pointed at.
std::vector<IdMarker> project_markers(const std::vector<ObjectId>& ids, const Memory& memory,
                                      const Intrinsics& K, const Pose& pose);

//! Draws the markers on `bgr` (CV_8UC3) in place, in the order given (a later one on top).
void draw_id_markers(cv::Mat& bgr, const std::vector<IdMarker>& markers,
                     const IdMarkerStyle& style = {});

}  // namespace pom
