#include "pom/memory/image_encoder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <opencv2/core/check.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "pom/memory/errors.hpp"

// Four backends behind one registry (see make_encoder at the bottom):
//  - builtin_color      : colour-layout descriptor, the stand-in for CLIP in the OBJ and CTX slots;
//  - builtin_appearance : Lab colour histogram plus builtin_texture, the stand-in for DINOv2 in
//                         the DINO slot;
//  - builtin_texture    : gradient texture descriptor (the DINO slot's default before
//                         builtin_appearance; kept so that stored features stay comparable);
//  - onnx               : any image model (CLIP image tower, DINOv2) through OpenCV DNN.
// The builtins exist so that the memory runs (and re-identifies plausibly) with no model file.
// They are centred so that unrelated images score near 0 rather than near 0.8, which keeps the
// C.1 score (0.15·sigmoid(20·(c − 0.925)) + 0.85·cos_dino, gate 0.45) meaningful for them.

namespace pom {
namespace {

constexpr double kPi = 3.14159265358979323846;

void check_bgr_image(const cv::Mat& bgr, const std::string& model) {
  if (bgr.empty()) {
    throw InputError("image encoder '" + model + "': the image is empty");
  }
  if (bgr.type() != CV_8UC3) {
    throw InputError("image encoder '" + model + "': expected a CV_8UC3 BGR image, got " +
                     cv::typeToString(bgr.type()) + " (" + std::to_string(bgr.cols) + "x" +
                     std::to_string(bgr.rows) + ")");
  }
}

//! Resize for the builtin descriptors. OpenCV 4.6's INTER_AREA is exact but slow for
//! non-integer ratios (measured here: about 50 µs for 80x80 -> 64x64 and 0.9 ms for 640x480 ->
//! 64x64), bilinear costs a few µs and only aliases badly beyond a ratio of 2. So: bilinear for
//! small ratios; for large ones bilinear to twice the size, then OpenCV's fast exact 2x area
//! step (each output pixel then averages 16 source samples).
cv::Mat resize_to(const cv::Mat& img, cv::Size size) {
  if (img.size() == size) return img;
  cv::Mat out;
  if (img.cols >= 2 * size.width && img.rows >= 2 * size.height) {
    cv::Mat twice;
    cv::resize(img, twice, size * 2, 0, 0, cv::INTER_LINEAR);
    cv::resize(twice, out, size, 0, 0, cv::INTER_AREA);
  } else {
    cv::resize(img, out, size, 0, 0, cv::INTER_LINEAR);
  }
  return out;
}

//! Shrinks so that the longer side is at most `max_side`; never enlarges.
cv::Mat shrink_to(const cv::Mat& img, int max_side) {
  const int longer = std::max(img.cols, img.rows);
  if (longer <= max_side) return img;
  const double s = double(max_side) / longer;
  return resize_to(img, cv::Size(std::max(1, int(std::lround(img.cols * s))),
                                 std::max(1, int(std::lround(img.rows * s)))));
}

//! Soft assignment of a value to three neighbouring bins with a Gaussian kernel (width in bin
//! units). Soft binning is what keeps the descriptors stable under brightness ×0.9 and noise:
//! with hard bins a colour near a bin edge flips bins and the Hellinger cosine drops to ~0.
struct SoftBin {
  std::array<int, 3> bin{};
  std::array<float, 3> weight{};
};

//! `pos` is the value in bin units (bin i is centred at i). Circular bins wrap around; linear
//! ones fold the mass that falls off either end into the end bin.
SoftBin soft_bin(double pos, int bins, bool circular, double sigma) {
  SoftBin sb;
  const int nearest = int(std::lround(pos));
  double total = 0;
  for (int k = 0; k < 3; ++k) {
    const int b = nearest + k - 1;
    const double d = b - pos;
    const double w = std::exp(-d * d / (2 * sigma * sigma));
    sb.bin[k] = circular ? ((b % bins) + bins) % bins : std::clamp(b, 0, bins - 1);
    sb.weight[k] = float(w);
    total += w;
  }
  for (float& w : sb.weight) w = float(w / total);
  return sb;
}

//! Removes the mean of a block (its component along the all-ones direction) so that two
//! histograms with nothing in common get a cosine near 0 instead of a positive one.
void centre(float* v, int n) {
  double mean = 0;
  for (int i = 0; i < n; ++i) mean += v[i];
  mean /= n;
  for (int i = 0; i < n; ++i) v[i] = float(v[i] - mean);
}

void l2_normalise(std::vector<float>& v) {
  double n2 = 0;
  for (float x : v) n2 += double(x) * x;
  if (n2 <= 0) return;
  const float inv = float(1.0 / std::sqrt(n2));
  for (float& x : v) x *= inv;
}

//! Unsigned gradient orientation atan2(gy, gx) mod π, in [0, π]. Inline and branch-free, where
//! cv::fastAtan2 is an out-of-line call that cost a tenth of the texture encoder. 7th-order
//! arctangent polynomial on [0, 1]; at most 2e-4 rad off for integer gradients.
inline float unsigned_orientation(float gx, float gy) {
  const float ax = std::fabs(gx), ay = std::fabs(gy);
  const float a = std::min(ax, ay) / (std::max(ax, ay) + 1e-20f);
  const float s = a * a;
  float r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  r = ay > ax ? float(kPi / 2) - r : r;     // [0, π/2] for the first quadrant
  return gx * gy < 0 ? float(kPi) - r : r;  // second quadrant, same orientation as the fourth
}

// ------------------------------------------------------------------------------------------------
// builtin_color: on a copy at most 32 px on its longer side, a soft joint HSV histogram (12 hue ×
// 3 sat × 3 val, plus 4 grey levels for pixels without a reliable hue) of each 2×2 quadrant and
// of the whole image (their sum); each block Hellinger-mapped (sqrt of the mass fractions),
// centred, weighted (whole image 1, each quadrant 1/2, so that layout and global colour weigh
// the same); the lot L2-normalised. 5 blocks × 112 = 560 values.

class ColorLayoutEncoder final : public ImageEncoder {
 public:
  static constexpr int kHueBins = 12, kSatBins = 3, kValBins = 3, kGreyBins = 4;
  static constexpr int kChromaticBins = kHueBins * kSatBins * kValBins;
  static constexpr int kBlockSize = kChromaticBins + kGreyBins;  // 112
  static constexpr int kBlocks = 5;                              // whole image + 2×2 grid
  //! Work on a copy whose longer side is at most this: a colour histogram needs few pixels,
  //! and averaging down to it also removes most sensor noise.
  static constexpr int kMaxSide = 32;
  //! Gaussian soft-binning widths, in bins. Hue is narrower: it does not move with brightness,
  //! and red vs yellow (57 degrees apart) must stay apart.
  static constexpr double kHueSigma = 0.5, kSoftBinSigma = 0.6;
  //! Chroma (max − min of B, G, R, 0..1) below kGreyChroma has no reliable hue and goes to the
  //! grey bins; above kColourChroma it is fully chromatic; linear blend in between. Noise of
  //! σ = 5 grey levels gives a grey surface a chroma of about 0.03 before the shrink.
  static constexpr double kGreyChroma = 0.06, kColourChroma = 0.18;
  static constexpr float kWholeWeight = 1.0f, kQuadrantWeight = 0.5f;

  ColorLayoutEncoder() : name_("builtin_color_v1") {
    for (int i = 0; i < 256; ++i) {
      // HSV_FULL: hue 0..255 covers 0..360 degrees; bin 0 is centred on red.
      hue_[i] = soft_bin(i * kHueBins / 256.0, kHueBins, true, kHueSigma);
      sat_[i] = soft_bin(i / 255.0 * kSatBins - 0.5, kSatBins, false, kSoftBinSigma);
      val_[i] = soft_bin(i / 255.0 * kValBins - 0.5, kValBins, false, kSoftBinSigma);
      grey_[i] = soft_bin(i / 255.0 * kGreyBins - 0.5, kGreyBins, false, kSoftBinSigma);
      const double t = (i / 255.0 - kGreyChroma) / (kColourChroma - kGreyChroma);
      chromatic_[i] = float(std::clamp(t, 0.0, 1.0));
    }
  }

  const std::string& model_name() const override { return name_; }
  int dimension() const override { return kBlocks * kBlockSize; }

  Feature encode(const cv::Mat& bgr) const override {
    check_bgr_image(bgr, name_);
    cv::Mat hsv;
    cv::cvtColor(shrink_to(bgr, kMaxSide), hsv, cv::COLOR_BGR2HSV_FULL);

    // Quadrant histograms; the whole-image one is their sum.
    std::array<std::array<float, kBlockSize>, 4> quad{};
    // A pixel is in the right (bottom) half when its centre x + 0.5 is past cols / 2.
    for (int y = 0; y < hsv.rows; ++y) {
      const unsigned char* p = hsv.ptr<unsigned char>(y);
      const int qy = (2 * y + 1 > hsv.rows) ? 2 : 0;
      for (int x = 0; x < hsv.cols; ++x, p += 3) {
        float* h = quad[qy + ((2 * x + 1 > hsv.cols) ? 1 : 0)].data();
        const int s = p[1], v = p[2];
        const int chroma = (s * v + 127) / 255;
        const float wc = chromatic_[chroma];
        if (wc > 0) {
          const SoftBin& hb = hue_[p[0]];
          const SoftBin& sb = sat_[s];
          const SoftBin& vb = val_[v];
          for (int i = 0; i < 3; ++i) {
            const float wh = wc * hb.weight[i];
            float* hrow = h + hb.bin[i] * (kSatBins * kValBins);
            for (int j = 0; j < 3; ++j) {
              const float whs = wh * sb.weight[j];
              float* srow = hrow + sb.bin[j] * kValBins;
              srow[vb.bin[0]] += whs * vb.weight[0];
              srow[vb.bin[1]] += whs * vb.weight[1];
              srow[vb.bin[2]] += whs * vb.weight[2];
            }
          }
        }
        if (wc < 1) {
          const SoftBin& gb = grey_[v];
          const float wg = 1 - wc;
          for (int k = 0; k < 3; ++k) h[kChromaticBins + gb.bin[k]] += wg * gb.weight[k];
        }
      }
    }

    Feature f;
    f.model = name_;
    f.values.assign(std::size_t(kBlocks) * kBlockSize, 0.0f);
    float* whole = f.values.data();
    for (int q = 0; q < 4; ++q) {
      for (int i = 0; i < kBlockSize; ++i) whole[i] += quad[q][i];
    }
    put_block(whole, whole, kWholeWeight);
    for (int q = 0; q < 4; ++q) {
      put_block(quad[q].data(), f.values.data() + (q + 1) * kBlockSize, kQuadrantWeight);
    }
    l2_normalise(f.values);
    return f;
  }

 private:
  //! Hellinger map of one histogram (sqrt of the mass fractions: a unit vector), centred and
  //! weighted. An empty quadrant (a 1-pixel-wide image) stays zero.
  static void put_block(const float* hist, float* out, float weight) {
    double total = 0;
    for (int i = 0; i < kBlockSize; ++i) total += hist[i];
    if (total <= 0) {
      std::fill(out, out + kBlockSize, 0.0f);
      return;
    }
    for (int i = 0; i < kBlockSize; ++i) out[i] = float(std::sqrt(hist[i] / total));
    centre(out, kBlockSize);
    for (int i = 0; i < kBlockSize; ++i) out[i] *= weight;
  }

  std::string name_;
  std::array<SoftBin, 256> hue_, sat_, val_, grey_;
  std::array<float, 256> chromatic_{};
};

// ------------------------------------------------------------------------------------------------
// builtin_texture: on a 64×64 grey copy (aspect not kept), slightly blurred, central-difference
// gradients. Per cell of a 4×4 grid (bilinear spatial weights): an unsigned orientation
// histogram (8 bins of 22.5°, linear interpolation, weighted by gradient magnitude) plus a
// "flat" bin holding a fixed noise-floor mass, the nine mass-normalised (so contrast-invariant)
// and centred; then the cell's orientation coherence as a double-angle vector
// (Jxx − Jyy, 2·Jxy) / (Jxx + Jyy + floor²), which is what separates a checkerboard (both
// orientations in a cell, coherence 0) from stripes (one, coherence 1). Last, the mean colour in
// an opponent space (L − ½, (R − G)/2, (R + G)/4 − B/2), weighted. The lot L2-normalised.
// 16 cells × 11 + 3 = 179 values.

class TextureEncoder final : public ImageEncoder {
 public:
  static constexpr int kSide = 64;                        //!< working size, pixels
  static constexpr int kGrid = 4;                         //!< cells per side
  static constexpr int kCellSide = kSide / kGrid;         //!< 16 px
  static constexpr int kOrientationBins = 8;              //!< over 0..180 degrees
  static constexpr int kHistSize = kOrientationBins + 1;  //!< + the flat bin
  static constexpr int kCellSize = kHistSize + 2;         //!< + the coherence vector
  static constexpr int kColourSize = 3;
  //! Blur (σ, pixels of the 64×64 copy) before the gradients. Without it a fine pattern near
  //! the resolution limit (a 4-px checkerboard) changes its horizontal/vertical balance with the
  //! sub-pixel phase, so a 3-px shift of the crop dropped the cosine to 0.7.
  static constexpr double kBlurSigma = 0.8;
  //! Noise floor of the gradient magnitude (central differences, grey levels over 2 px): each
  //! cell's flat bin holds this much mass per pixel, so a cell whose mean magnitude is well
  //! below it reads as flat. Noise of σ = 5 grey levels gives a mean magnitude of about 1.4
  //! after the resize and blur; a 100-level, 5-px checkerboard about 55.
  static constexpr double kFlatMagnitude = 6.0;
  //! Weight of the coherence vector relative to the (unit-mass) cell histogram. 1.0 puts
  //! stripes vs checkerboard at 0.28 (0.40 with 0.5) and keeps perturbed copies at ≥ 0.96.
  static constexpr double kCoherenceWeight = 1.0;
  //! Weight of the mean-colour block: a few percent of the descriptor's energy for a saturated
  //! colour (about 4% for a red object), at most about 15%, since the DINO slot is mostly about
  //! structure.
  static constexpr double kColourWeight = 2.0;

  TextureEncoder() : name_("builtin_texture_v1") {
    // Bilinear cell weights along one axis; pixels beyond the outer cell centres fold into the
    // outer cell, so every pixel carries weight 1 and every cell the same total (16 per axis).
    for (int x = 0; x < kSide; ++x) {
      const double c = (x + 0.5) / kCellSide - 0.5;
      int c0 = int(std::floor(c));
      double f = c - c0;
      if (c0 < 0) {
        c0 = 0;
        f = 0;
      } else if (c0 >= kGrid - 1) {
        c0 = kGrid - 1;
        f = 0;
      }
      axis_[x] = {c0, std::min(c0 + 1, kGrid - 1), float(1 - f), float(f)};
    }
  }

  const std::string& model_name() const override { return name_; }
  int dimension() const override { return kGrid * kGrid * kCellSize + kColourSize; }

  Feature encode(const cv::Mat& bgr) const override {
    check_bgr_image(bgr, name_);
    const cv::Mat small = resize_to(bgr, cv::Size(kSide, kSide));
    cv::Mat grey;
    cv::cvtColor(small, grey, cv::COLOR_BGR2GRAY);
    cv::GaussianBlur(grey, grey, cv::Size(5, 5), kBlurSigma, kBlurSigma, cv::BORDER_REPLICATE);

    // Per cell: 8 orientation masses, then Jxx, Jyy, Jxy. The bilinear spatial weights are
    // separable: a row is first spread over the 4 column cells, then the row sums over the
    // (at most 2) row cells, which halves the work per pixel.
    constexpr int kAcc = kOrientationBins + 3;
    std::array<std::array<float, kAcc>, kGrid * kGrid> cells{};
    constexpr float kBinsPerRadian = float(kOrientationBins / kPi);
    for (int y = 0; y < kSide; ++y) {
      const unsigned char* up = grey.ptr<unsigned char>(std::max(y - 1, 0));
      const unsigned char* row = grey.ptr<unsigned char>(y);
      const unsigned char* down = grey.ptr<unsigned char>(std::min(y + 1, kSide - 1));
      // Pass 1, branch-free: gradients, magnitude, orientation in bins.
      std::array<float, kSide> gx, gy, mag, pos;
      for (int x = 0; x < kSide; ++x) {
        // Central differences, replicated border.
        gx[x] = float(row[std::min(x + 1, kSide - 1)]) - float(row[std::max(x - 1, 0)]);
        gy[x] = float(down[x]) - float(up[x]);
        mag[x] = std::sqrt(gx[x] * gx[x] + gy[x] * gy[x]);
        pos[x] = unsigned_orientation(gx[x], gy[x]) * kBinsPerRadian;  // 0..8
      }
      // Pass 2: soft orientation bins × bilinear column cells, and the structure tensor. The
      // row is walked in spans of constant (left cell, right cell) so that the tensor sums stay
      // in registers; only the orientation masses are scattered.
      std::array<std::array<float, kAcc>, kGrid> row_cells{};
      for (int span = 0; span <= kGrid; ++span) {
        const int x_begin = std::max(0, span * kCellSide - kCellSide / 2);
        const int x_end = std::min(kSide, span * kCellSide + kCellSide / 2);
        std::array<float, kAcc>& left = row_cells[axis_[x_begin].cell[0]];
        std::array<float, kAcc>& right = row_cells[axis_[x_begin].cell[1]];
        float lxx = 0, lyy = 0, lxy = 0, rxx = 0, ryy = 0, rxy = 0;
        for (int x = x_begin; x < x_end; ++x) {
          const float m = mag[x];
          const int b0 = std::min(int(pos[x]), kOrientationBins - 1);
          const float fb = pos[x] - b0;
          const int b1 = (b0 + 1) % kOrientationBins;  // 180 degrees wraps to 0
          const float m0 = m * (1 - fb), m1 = m * fb;
          const float wl = axis_[x].w[0], wr = axis_[x].w[1];
          left[b0] += wl * m0;
          left[b1] += wl * m1;
          right[b0] += wr * m0;
          right[b1] += wr * m1;
          const float xx = gx[x] * gx[x], yy = gy[x] * gy[x], xy = gx[x] * gy[x];
          lxx += wl * xx;
          lyy += wl * yy;
          lxy += wl * xy;
          rxx += wr * xx;
          ryy += wr * yy;
          rxy += wr * xy;
        }
        left[kOrientationBins] += lxx;
        left[kOrientationBins + 1] += lyy;
        left[kOrientationBins + 2] += lxy;
        right[kOrientationBins] += rxx;
        right[kOrientationBins + 1] += ryy;
        right[kOrientationBins + 2] += rxy;
      }
      const AxisWeights& ay = axis_[y];
      for (int j = 0; j < 2; ++j) {
        if (ay.w[j] == 0) continue;
        for (int cx = 0; cx < kGrid; ++cx) {
          std::array<float, kAcc>& c = cells[ay.cell[j] * kGrid + cx];
          for (int k = 0; k < kAcc; ++k) c[k] += ay.w[j] * row_cells[cx][k];
        }
      }
    }

    Feature f;
    f.model = name_;
    f.values.assign(std::size_t(dimension()), 0.0f);
    const double cell_weight = double(kCellSide) * kCellSide;  // total pixel weight per cell
    const double flat_mass = kFlatMagnitude * cell_weight;
    const double tensor_floor = kFlatMagnitude * kFlatMagnitude * cell_weight;
    for (int c = 0; c < kGrid * kGrid; ++c) {
      float* out = f.values.data() + c * kCellSize;
      const std::array<float, kAcc>& cell = cells[c];
      double total = flat_mass;
      for (int b = 0; b < kOrientationBins; ++b) total += cell[b];
      for (int b = 0; b < kOrientationBins; ++b) out[b] = float(cell[b] / total);
      out[kOrientationBins] = float(flat_mass / total);
      centre(out, kHistSize);
      const double jxx = cell[kOrientationBins], jyy = cell[kOrientationBins + 1],
                   jxy = cell[kOrientationBins + 2];
      const double energy = jxx + jyy + tensor_floor;
      out[kHistSize] = float(kCoherenceWeight * (jxx - jyy) / energy);
      out[kHistSize + 1] = float(kCoherenceWeight * 2 * jxy / energy);
    }
    const cv::Scalar mean = cv::mean(small);  // B, G, R in 0..255
    const double b = mean[0] / 255, g = mean[1] / 255, r = mean[2] / 255;
    float* colour = f.values.data() + kGrid * kGrid * kCellSize;
    colour[0] = float(kColourWeight * ((r + g + b) / 3 - 0.5));
    colour[1] = float(kColourWeight * (r - g) / 2);
    colour[2] = float(kColourWeight * ((r + g) / 4 - b / 2));
    l2_normalise(f.values);
    return f;
  }

 private:
  struct AxisWeights {
    std::array<int, 2> cell;
    std::array<float, 2> w;
  };
  std::string name_;
  std::array<AxisWeights, kSide> axis_{};
};

// ------------------------------------------------------------------------------------------------
// builtin_appearance: the stand-in for DINOv2 in the DINO slot (the default). builtin_texture
// alone hardly sees colour (its mean-colour block is a few percent of its energy), so two mugs
// of one shape in red and blue scored 0.46-0.82 on the C.1 score, above the 0.45 gate. Here:
//  - colour block, kColourEnergy of the squared norm: on a copy at most 32 px on its longer side,
//    in CIE Lab (L 0..100, a and b about -127..127), a soft joint histogram of 8 L × 15 a × 15 b
//    bins in which each pixel counts with a 2D Gaussian weight about the centre of the crop
//    (crops are unpadded detection boxes: their edges and corners are mostly background); then
//    Hellinger-mapped (sqrt of the mass fractions), centred, scaled to norm sqrt(kColourEnergy);
//  - texture block, the rest: builtin_texture's descriptor of the same crop (unit length),
//    scaled to norm sqrt(1 − kColourEnergy).
// The lot L2-normalised, so cos = kColourEnergy·cos(colour) + (1 − kColourEnergy)·cos(texture).
// 8·15·15 + 179 = 1979 values. The bin counts and widths are measured (docs/algorithms.md, C.1,
// "Built-in appearance descriptor"): on simulated scenes, finer chroma bins kept separating more
// same-category pairs up to 15 a bins, and 8 L bins are what keeps a grey and a black object
// apart; a perturbed view of one object stayed at >= 0.82 with all of them.

class AppearanceEncoder final : public ImageEncoder {
 public:
  static constexpr int kLBins = 8, kABins = 15;                 //!< a and b share the bin count
  static constexpr int kColourSize = kLBins * kABins * kABins;  // 1800
  //! A colour histogram needs few pixels, and averaging down to 32 px removes most noise.
  static constexpr int kMaxSide = 32;
  //! a and b bins span [−kAbLimit, kAbLimit], 15 units a bin; sRGB reaches a −86..98 and
  //! b −108..94. The odd bin count centres the grey axis (a = b = 0) on a bin, so a grey
  //! surface does not split between two bins that noise then tips one way or the other.
  static constexpr double kAbLimit = 112.5;
  //! Gaussian soft-binning widths, in bins (L bins are 12.5 units wide, a and b bins 15).
  //! Brightness ×0.9 moves L by 4-8 units and a, b by about 8%, under a bin, which the soft
  //! bins absorb. Coarser or softer L bins (4 of σ = 0.6, 6, or 8 of σ = 0.7) left a grey and
  //! a black object of one shape at 0.65, 0.49 and 0.47 on the C.1 score, over the 0.45 gate.
  static constexpr double kLSigma = 0.5, kAbSigma = 0.5;
  //! Spatial weight exp(−(dx² + dy²)/2) with dx, dy the offsets from the crop centre in units
  //! of kCentreSigma times its width and height: 0.14 at the middle of an edge, 0.02 in a
  //! corner. Measured: 0.3 left grey vs black at 0.52 (with 6 L bins; 0.49 at 0.25); 0.2
  //! separated 1% more same-category pairs than 0.25 and lowered same-object scores a little.
  static constexpr double kCentreSigma = 0.25;
  //! Share of the squared norm (so of the cosine) held by the colour block. Same-shape objects
  //! of different colours have texture cosines up to about 0.95, so the texture block alone adds
  //! up to 0.2 · 0.95 = 0.19 to their cosine; 0.85 moved the simulated shares at the gate by
  //! under half a point.
  static constexpr double kColourEnergy = 0.8;
  //! The lookup tables of the soft bins sample L, a and b every kLutStep units.
  static constexpr double kLutStep = 0.25;

  AppearanceEncoder() : name_("builtin_appearance_v1") {
    const int l_entries = int(100 / kLutStep) + 1, ab_entries = int(2 * 128 / kLutStep) + 1;
    l_.resize(std::size_t(l_entries));
    for (int i = 0; i < l_entries; ++i) {
      l_[std::size_t(i)] = soft_bin(i * kLutStep / 100 * kLBins - 0.5, kLBins, false, kLSigma);
    }
    ab_.resize(std::size_t(ab_entries));
    for (int i = 0; i < ab_entries; ++i) {
      const double v = i * kLutStep - 128;
      ab_[std::size_t(i)] =
          soft_bin((v + kAbLimit) / (2 * kAbLimit) * kABins - 0.5, kABins, false, kAbSigma);
    }
  }

  const std::string& model_name() const override { return name_; }
  int dimension() const override { return kColourSize + texture_.dimension(); }

  Feature encode(const cv::Mat& bgr) const override {
    check_bgr_image(bgr, name_);
    cv::Mat unit, lab;
    shrink_to(bgr, kMaxSide).convertTo(unit, CV_32FC3, 1.0 / 255);
    cv::cvtColor(unit, lab, cv::COLOR_BGR2Lab);
    const std::vector<float> wx = centre_weights(lab.cols), wy = centre_weights(lab.rows);

    std::array<float, kColourSize> hist{};
    const int l_last = int(l_.size()) - 1, ab_last = int(ab_.size()) - 1;
    for (int y = 0; y < lab.rows; ++y) {
      const float* p = lab.ptr<float>(y);
      for (int x = 0; x < lab.cols; ++x, p += 3) {
        const float w = wx[std::size_t(x)] * wy[std::size_t(y)];
        const SoftBin& lb =
            l_[std::size_t(std::clamp(int(std::lround(p[0] / kLutStep)), 0, l_last))];
        const SoftBin& ab =
            ab_[std::size_t(std::clamp(int(std::lround((p[1] + 128) / kLutStep)), 0, ab_last))];
        const SoftBin& bb =
            ab_[std::size_t(std::clamp(int(std::lround((p[2] + 128) / kLutStep)), 0, ab_last))];
        for (int i = 0; i < 3; ++i) {
          float* lrow = hist.data() + lb.bin[i] * (kABins * kABins);
          const float wl = w * lb.weight[i];
          for (int j = 0; j < 3; ++j) {
            float* arow = lrow + ab.bin[j] * kABins;
            const float wla = wl * ab.weight[j];
            arow[bb.bin[0]] += wla * bb.weight[0];
            arow[bb.bin[1]] += wla * bb.weight[1];
            arow[bb.bin[2]] += wla * bb.weight[2];
          }
        }
      }
    }

    Feature f;
    f.model = name_;
    f.values.assign(std::size_t(dimension()), 0.0f);
    double total = 0;
    for (float h : hist) total += h;
    float* colour = f.values.data();
    if (total > 0) {
      for (int i = 0; i < kColourSize; ++i)
        colour[i] = float(std::sqrt(hist[std::size_t(i)] / total));
      centre(colour, kColourSize);
      scale_to_norm(colour, kColourSize, std::sqrt(kColourEnergy));
    }
    const Feature texture = texture_.encode(bgr);
    const float tw = float(std::sqrt(1 - kColourEnergy));
    for (std::size_t i = 0; i < texture.values.size(); ++i) {
      f.values[kColourSize + i] = tw * texture.values[i];
    }
    l2_normalise(f.values);
    return f;
  }

 private:
  //! Gaussian weight of each pixel column (or row) of an image `n` pixels wide, by its centre.
  static std::vector<float> centre_weights(int n) {
    std::vector<float> w(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const double d = ((i + 0.5) / n - 0.5) / kCentreSigma;
      w[std::size_t(i)] = float(std::exp(-0.5 * d * d));
    }
    return w;
  }

  static void scale_to_norm(float* v, int n, double norm) {
    double n2 = 0;
    for (int i = 0; i < n; ++i) n2 += double(v[i]) * v[i];
    if (n2 <= 0) return;
    const float s = float(norm / std::sqrt(n2));
    for (int i = 0; i < n; ++i) v[i] *= s;
  }

  std::string name_;
  TextureEncoder texture_;
  std::vector<SoftBin> l_, ab_;  //!< soft bins of L and of a or b, every kLutStep units
};

// ------------------------------------------------------------------------------------------------
// onnx: the preprocessing CLIP and DINOv2 were trained with: resize so that the input box covers
// the image's shorter side (divided by crop_fraction), centre-crop the box, scale to 0..1,
// subtract the mean and divide by the stddev per channel, NCHW float. Resizing uses area
// averaging when shrinking (close to PIL's antialiased bicubic) and bicubic when enlarging. The
// output (the named one, or the last) is flattened as is; CLIP/DINO towers are not L2-normalised
// here since the cosine does not need it.

class OnnxEncoder final : public ImageEncoder {
 public:
  explicit OnnxEncoder(const EncoderConfig& config) : config_(config) {
    validate();
    const std::filesystem::path path(config_.model_path);
    name_ = "onnx:" + (config_.name.empty() ? path.stem().string() : config_.name);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      throw InputError("onnx encoder: model file '" + config_.model_path +
                       "' does not exist or is not a regular file");
    }
    try {
      net_ = cv::dnn::readNetFromONNX(config_.model_path);
    } catch (const cv::Exception& e) {
      throw InputError("onnx encoder: cannot load model '" + config_.model_path + "': " + e.what());
    }
    if (net_.empty()) {
      throw InputError("onnx encoder: model '" + config_.model_path + "' has no layers");
    }
    // Dry run on a mid-grey image to learn the output size (and fail now, not on frame 1).
    const cv::Mat grey(config_.input_height, config_.input_width, CV_8UC3, cv::Scalar::all(128));
    const std::string input = "[1, 3, " + std::to_string(config_.input_height) + ", " +
                              std::to_string(config_.input_width) + "]";
    const std::string want =
        config_.token == "cls"
            ? "[1, T, " + (config_.dimension > 0 ? std::to_string(config_.dimension) : "D") + "]"
            : "[1, " + (config_.dimension > 0 ? std::to_string(config_.dimension) : "D") + "]";
    try {
      dimension_ = int(run(preprocess(grey)).size());
    } catch (const InputError& e) {
      throw InputError("onnx encoder: model '" + config_.model_path + "' fails on a " + input +
                       " input (expected output " + want + "): " + e.what());
    }
    if (dimension_ == 0) {
      throw InputError("onnx encoder: model '" + config_.model_path + "' produces no output");
    }
    if (config_.dimension > 0 && dimension_ != config_.dimension) {
      throw InputError("onnx encoder: model '" + config_.model_path + "' for input " + input +
                       " gives a feature of " + std::to_string(dimension_) +
                       " values, expected output " + want);
    }
  }

  const std::string& model_name() const override { return name_; }
  int dimension() const override { return dimension_; }

  Feature encode(const cv::Mat& bgr) const override {
    check_bgr_image(bgr, name_);
    Feature f;
    f.model = name_;
    f.values = run(preprocess(bgr));
    if (int(f.values.size()) != dimension_) {
      throw InputError("onnx encoder '" + name_ + "': output has " +
                       std::to_string(f.values.size()) + " values, expected " +
                       std::to_string(dimension_));
    }
    return f;
  }

 private:
  void validate() const {
    auto bad = [](const std::string& key, const std::string& rule) {
      throw InputError("onnx encoder: " + key + " " + rule);
    };
    if (config_.model_path.empty()) bad("model_path", "is required");
    if (config_.input_width <= 0 || config_.input_height <= 0) {
      bad("input_width/input_height", "must be positive");
    }
    if (config_.mean.size() != 3 && config_.mean.size() != 1) bad("mean", "needs 1 or 3 values");
    if (config_.stddev.size() != 3 && config_.stddev.size() != 1) {
      bad("stddev", "needs 1 or 3 values");
    }
    for (double s : config_.stddev) {
      if (!(s > 0) || !std::isfinite(s)) bad("stddev", "values must be positive and finite");
    }
    for (double m : config_.mean) {
      if (!std::isfinite(m)) bad("mean", "values must be finite");
    }
    if (!(config_.crop_fraction > 0 && config_.crop_fraction <= 1)) {
      bad("crop_fraction", "must be in (0, 1]");
    }
    if (config_.token != "all" && config_.token != "cls") bad("token", "must be all or cls");
    if (config_.dimension < 0) bad("dimension", "must be >= 0");
  }

  cv::Mat preprocess(const cv::Mat& bgr) const {
    const int w = config_.input_width, h = config_.input_height;
    const double scale =
        std::max(double(w) / bgr.cols, double(h) / bgr.rows) / config_.crop_fraction;
    const cv::Size resized(std::max(w, int(std::lround(bgr.cols * scale))),
                           std::max(h, int(std::lround(bgr.rows * scale))));
    cv::Mat img = bgr;
    if (resized != bgr.size()) {
      cv::resize(bgr, img, resized, 0, 0, scale < 1 ? cv::INTER_AREA : cv::INTER_CUBIC);
    }
    const cv::Mat crop = img(cv::Rect((img.cols - w) / 2, (img.rows - h) / 2, w, h));
    cv::Mat blob = cv::dnn::blobFromImage(crop, 1.0 / 255, cv::Size(), cv::Scalar(),
                                          config_.swap_rb, false, CV_32F);
    // config.mean / stddev are listed R, G, B; the blob's channel 0 is R when swap_rb, B if not.
    for (int c = 0; c < 3; ++c) {
      const int rgb = config_.swap_rb ? c : 2 - c;
      const double m = config_.mean.size() == 3 ? config_.mean[rgb] : config_.mean[0];
      const double s = config_.stddev.size() == 3 ? config_.stddev[rgb] : config_.stddev[0];
      cv::Mat plane(h, w, CV_32F, blob.ptr<float>(0, c));
      plane.convertTo(plane, CV_32F, 1.0 / s, -m / s);
    }
    return blob;
  }

  std::vector<float> run(const cv::Mat& blob) const {
    // cv::dnn::Net::forward is neither const nor reentrant, and its output may alias the net's
    // buffers: copy it out before unlocking.
    std::lock_guard<std::mutex> lock(mutex_);
    cv::Mat out;
    try {
      net_.setInput(blob);
      out = config_.output.empty() ? net_.forward() : net_.forward(config_.output);
    } catch (const cv::Exception& e) {
      throw InputError("onnx encoder '" + name_ + "': forward pass failed" +
                       (config_.output.empty() ? "" : " (output '" + config_.output + "')") + ": " +
                       e.what());
    }
    if (out.depth() != CV_32F) out.convertTo(out, CV_32F);
    if (!out.isContinuous()) out = out.clone();
    const float* p = out.ptr<float>();
    std::size_t n = out.total() * out.channels();
    if (config_.token == "cls") {  // row 0 of [1, T, D]
      if (out.dims != 3 || out.size[0] != 1) {
        std::string shape;
        for (int i = 0; i < out.dims; ++i) shape += (i ? ", " : "") + std::to_string(out.size[i]);
        throw InputError("onnx encoder '" + name_ +
                         "': token: cls needs a [1, T, D] output, got [" + shape + "]");
      }
      n = std::size_t(out.size[2]);
    }
    if (!cv::checkRange(out)) {
      throw InputError("onnx encoder '" + name_ +
                       "': the model output holds NaN or infinite values");
    }
    return std::vector<float>(p, p + n);
  }

  EncoderConfig config_;
  std::string name_;
  int dimension_ = 0;
  mutable std::mutex mutex_;
  mutable cv::dnn::Net net_;
};

// ------------------------------------------------------------------------------------------------
// The registry: config.type -> factory. Adding a backend is one line here.

using EncoderFactory = std::unique_ptr<ImageEncoder> (*)(const EncoderConfig&);
struct Backend {
  const char* type;
  EncoderFactory make;
};

const std::array<Backend, 4>& backends() {
  static const std::array<Backend, 4> kBackends = {{
      {"builtin_color",
       [](const EncoderConfig&) -> std::unique_ptr<ImageEncoder> {
         return std::make_unique<ColorLayoutEncoder>();
       }},
      {"builtin_texture",
       [](const EncoderConfig&) -> std::unique_ptr<ImageEncoder> {
         return std::make_unique<TextureEncoder>();
       }},
      {"builtin_appearance",
       [](const EncoderConfig&) -> std::unique_ptr<ImageEncoder> {
         return std::make_unique<AppearanceEncoder>();
       }},
      {"onnx",
       [](const EncoderConfig& c) -> std::unique_ptr<ImageEncoder> {
         return std::make_unique<OnnxEncoder>(c);
       }},
  }};
  return kBackends;
}

}  // namespace

void apply_encoder_preset(EncoderConfig& c, const std::string& preset) {
  c.input_width = c.input_height = 224;
  c.swap_rb = true;
  if (preset == "clip") {
    c.crop_fraction = 1.0;  // Resize(224) + CenterCrop(224)
    c.mean = {0.48145466, 0.4578275, 0.40821073};
    c.stddev = {0.26862954, 0.26130258, 0.27577711};
    c.token = "all";
  } else if (preset == "dinov2") {
    c.crop_fraction = 224.0 / 256.0;  // Resize(256) + CenterCrop(224)
    c.mean = {0.485, 0.456, 0.406};
    c.stddev = {0.229, 0.224, 0.225};
    c.token = "cls";
  } else {
    throw InputError("encoder preset must be clip or dinov2, got '" + preset + "'");
  }
}

std::unique_ptr<ImageEncoder> make_encoder(const EncoderConfig& config) {
  for (const Backend& b : backends()) {
    if (config.type == b.type) return b.make(config);
  }
  std::string known;
  for (const Backend& b : backends()) known += (known.empty() ? "" : ", ") + std::string(b.type);
  throw InputError("encoder type '" + config.type + "' is unknown (known: " + known + ")");
}

std::vector<std::string> encoder_types() {
  std::vector<std::string> types;
  for (const Backend& b : backends()) types.emplace_back(b.type);
  return types;
}

}  // namespace pom
