// TargetTracker (selectors/tracker.hpp): pyramidal Lucas–Kanade on the left images.
//
// The algorithm is J.-Y. Bouguet's, "Pyramidal Implementation of the Lucas Kanade Feature
// Tracker: Description of the Algorithm", Intel Corporation, Microprocessor Research Labs, 2000:
//
//   * Pyramid (Bouguet §2.1): level 0 is the image; level L is level L−1 smoothed by the 5-tap
//     binomial filter [1 4 6 4 1]/16 in x and y and subsampled by 2, so that the pixel at x of
//     level L sits at 2x of level L−1 and a point u of level 0 is u/2^L on level L. Borders are
//     reflected without repeating the edge pixel (…, 2, 1 | 0, 1, 2, …).
//   * Tracking (Bouguet §2.4): from the top level down, the guess of the level below is twice the
//     result of the level above (no initial flow at the top). On each level, the window of n × n
//     pixels around the point u of the first image I gives the spatial gradient matrix
//         G = Σ [Ix² IxIy; IxIy Iy²]
//     and the iteration
//         b_k = Σ (I(x) − J(x + g + ν_{k−1})) [Ix; Iy],   η_k = G⁻¹ b_k,   ν_k = ν_{k−1} + η_k
//     runs until |η_k| < ε or max_iterations. I, J and the gradient are read between pixels by
//     bilinear interpolation; the gradient is Scharr's 3×3 derivative ([−1 0 1] ⊗ [3 10 3]/32)
//     on the pixel grid of I, interpolated. Pixels of the window outside the image have no
//     gradient and so do not count.
//   * A window whose G has a smallest eigenvalue below kMinEigenvaluePerPixel · n² is
//     textureless: on level 0 the track is lost, on a coarser level that level is skipped (the
//     guess passes on unchanged). So is a window that lies entirely off its level. An update
//     that only undoes the one before (the iteration oscillates between two points) ends the
//     level half-way between them.
//
// The image pyramid holds pixels only; the derivatives are computed in track() for the one window
// on each level, which costs far less than the derivative images of whole levels.

#include "depthavoid/core/selectors/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace depthavoid {

namespace {

/// The smallest eigenvalue of G per window pixel, in (grey levels / px)², below which a window
/// is textureless. It is cv::calcOpticalFlowPyrLK's default minEigThreshold of 1e-4 in these
/// units: that function's G holds Scharr derivatives without the 1/32 and is scaled by 2^−20,
/// so 1e-4 · 2^20 / 32² = 0.1024 here (tests/test_tracker.cpp checks that both call the same
/// low-contrast windows textureless).
constexpr double kMinEigenvaluePerPixel = 1e-4 * 1048576.0 / 1024.0;

/// Index i of a row or column reflected into [0, n) without repeating the edge (reflect-101).
inline int reflect101(int i, int n) {
  if (n == 1) return 0;
  const int period = 2 * n - 2;
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - i;
}

/// Level `dst` ((w+1)/2 × (h+1)/2) from `src` (w × h): [1 4 6 4 1]/16 in y then x, every second
/// pixel, rounded to nearest. `sums` holds one row of vertical sums with two entries each side.
void pyramid_down(const std::vector<std::uint8_t>& src, int w, int h, std::vector<std::uint8_t>& dst, int dw, int dh,
                  std::vector<std::uint16_t>& sums) {
  std::uint16_t* v = sums.data() + 2;  // v[-2] … v[w+1]
  for (int y = 0; y < dh; ++y) {
    const std::uint8_t* r[5];
    for (int j = 0; j < 5; ++j) {
      r[j] = src.data() + static_cast<std::size_t>(reflect101(2 * y - 2 + j, h)) * static_cast<std::size_t>(w);
    }
    const std::uint8_t *r0 = r[0], *r1 = r[1], *r2 = r[2], *r3 = r[3], *r4 = r[4];
    for (int x = 0; x < w; ++x) {  // at most 16 · 255
      v[x] = static_cast<std::uint16_t>(r0[x] + r4[x] + 4 * (r1[x] + r3[x]) + 6 * r2[x]);
    }
    v[-2] = v[reflect101(-2, w)];
    v[-1] = v[reflect101(-1, w)];
    v[w] = v[reflect101(w, w)];
    v[w + 1] = v[reflect101(w + 1, w)];
    std::uint8_t* out = dst.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(dw);
    for (int x = 0; x < dw; ++x) {  // at most 256 · 255 + 128
      const std::uint16_t* s = v + 2 * x - 2;
      out[x] = static_cast<std::uint8_t>((s[0] + s[4] + 4 * (s[1] + s[3]) + 6 * s[2] + 128) >> 8);
    }
  }
}

/// The n × n window whose top-left sample is at (x, y) of a level of size w × h: its integer
/// corner, the bilinear weights of the fraction, and whether it touches the level at all
/// (x and y in [−n, size); otherwise, or for NaN, it is off the level).
struct Window {
  int x0 = 0, y0 = 0;
  float w00 = 0, w01 = 0, w10 = 0, w11 = 0;
};

inline bool window_at(double x, double y, int n, int w, int h, Window& out) {
  if (!(x >= -n && x < w && y >= -n && y < h)) return false;
  const double fx = std::floor(x), fy = std::floor(y);
  out.x0 = static_cast<int>(fx);
  out.y0 = static_cast<int>(fy);
  const float a = static_cast<float>(x - fx), b = static_cast<float>(y - fy);
  out.w00 = (1.0f - a) * (1.0f - b);
  out.w01 = a * (1.0f - b);
  out.w10 = (1.0f - a) * b;
  out.w11 = a * b;
  return true;
}

/// The nx × ny pixels of `level` (w × h, stride w) from (x0, y0) as floats into `out` (stride
/// nx), the border reflected where they leave the level; `columns` holds nx indices. Each pixel
/// is converted once here rather than at each of the four bilinear samples that read it.
void load_block(const std::uint8_t* level, int w, int h, int x0, int y0, int nx, int ny, float* __restrict out,
                int* columns) {
  const bool inside_x = x0 >= 0 && x0 + nx <= w;
  if (!inside_x) {
    for (int i = 0; i < nx; ++i) columns[i] = reflect101(x0 + i, w);
  }
  for (int j = 0; j < ny; ++j) {
    const int y = y0 + j >= 0 && y0 + j < h ? y0 + j : reflect101(y0 + j, h);
    const std::uint8_t* __restrict src = level + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    float* __restrict dst = out + static_cast<std::size_t>(j) * static_cast<std::size_t>(nx);
    if (inside_x) {
      src += x0;
      for (int i = 0; i < nx; ++i) dst[i] = static_cast<float>(src[i]);
    } else {
      for (int i = 0; i < nx; ++i) dst[i] = static_cast<float>(src[columns[i]]);
    }
  }
}

// The window's arrays have rows of m = n rounded up to a multiple of kBlock samples; the padding
// columns have no gradient, so they add nothing to G or b. The loops below are element-wise over
// such rows, which the compiler vectorises without a remainder and without reordering any float
// addition (a running sum along a row would be a chain of dependent additions): the sums run per
// column, over the rows, and the m column sums are added at the end.
constexpr int kBlock = 8;

inline int padded_width(int n) { return (n + kBlock - 1) / kBlock * kBlock; }

/// One row of m bilinear samples between rows r0 and r1 (reads m + 1 values of each).
inline void interpolate_row(const float* __restrict r0, const float* __restrict r1, const Window& win, int m,
                            float* __restrict out) {
  const float w00 = win.w00, w01 = win.w01, w10 = win.w10, w11 = win.w11;
  for (int i = 0; i < m; ++i) out[i] = w00 * r0[i] + w01 * r0[i + 1] + w10 * r1[i] + w11 * r1[i + 1];
}

/// Scharr's derivatives at the pixels c = 0 … count−1 of the middle row m (t above, b below; one
/// more pixel read each side), in grey levels per pixel (exact: small integers).
inline void scharr_row(const float* __restrict t, const float* __restrict m, const float* __restrict b, int count,
                       float* __restrict gx, float* __restrict gy) {
  for (int c = 0; c < count; ++c) {
    gx[c] = (3.0f * (t[c + 2] - t[c] + b[c + 2] - b[c]) + 10.0f * (m[c + 2] - m[c])) * (1.0f / 32.0f);
    gy[c] = (3.0f * (b[c] - t[c] + b[c + 2] - t[c + 2]) + 10.0f * (b[c + 1] - t[c + 1])) * (1.0f / 32.0f);
  }
}

/// G's terms Ix², IxIy, Iy² of one row, added to the column sums.
inline void gradient_row(const float* __restrict ix, const float* __restrict iy, int m, float* __restrict sxx,
                         float* __restrict sxy, float* __restrict syy) {
  for (int i = 0; i < m; ++i) {
    sxx[i] += ix[i] * ix[i];
    sxy[i] += ix[i] * iy[i];
    syy[i] += iy[i] * iy[i];
  }
}

/// b's terms (I − J)·Ix and (I − J)·Iy of one row, added to the column sums; J is sampled
/// between rows r0 and r1 by the expression of interpolate_row, so that J = I gives b = 0.
inline void mismatch_row(const float* __restrict r0, const float* __restrict r1, const Window& win,
                         const float* __restrict iv, const float* __restrict ix, const float* __restrict iy, int m,
                         float* __restrict sx, float* __restrict sy) {
  const float w00 = win.w00, w01 = win.w01, w10 = win.w10, w11 = win.w11;
  for (int i = 0; i < m; ++i) {
    const float j = w00 * r0[i] + w01 * r0[i + 1] + w10 * r1[i] + w11 * r1[i + 1];
    const float d = iv[i] - j;
    sx[i] += d * ix[i];
    sy[i] += d * iy[i];
  }
}

inline double total(const float* v, int m) {
  double t = 0;
  for (int i = 0; i < m; ++i) t += v[i];
  return t;
}

}  // namespace

void TargetTracker::shape(Pyramid& pyramid, int width, int height, int levels) {
  pyramid.resize(static_cast<std::size_t>(levels));
  for (int l = 0, w = width, h = height; l < levels; ++l, w = (w + 1) / 2, h = (h + 1) / 2) {
    Level& level = pyramid[static_cast<std::size_t>(l)];
    level.width = w;
    level.height = h;
    level.pixels.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));  // no-op once sized
  }
}

TargetTracker::TargetTracker(const TrackerConfig& config) : config_(config) {
  config_.validate();
  const auto n = static_cast<std::size_t>(config_.window_px);
  const auto m = static_cast<std::size_t>(padded_width(config_.window_px));
  scratch_.block.resize((n + 3) * (m + kBlock));
  scratch_.columns.resize(m + kBlock);
  scratch_.grid_x.resize((n + 1) * (m + 1));
  scratch_.grid_y.resize((n + 1) * (m + 1));
  scratch_.patch.resize(n * m);
  scratch_.patch_x.resize(n * m);
  scratch_.patch_y.resize(n * m);
  scratch_.sums.resize(3 * m);
}

void TargetTracker::push_frame(const cv::Mat& gray) {
  if (gray.empty()) detail::fail("TargetTracker::push_frame: the image is empty");
  if (gray.type() != CV_8UC1) {
    detail::fail("TargetTracker::push_frame: expected an 8-bit one-channel image, got type ", gray.type());
  }
  if (has_current_ && !current_.empty() && (current_[0].width != gray.cols || current_[0].height != gray.rows)) {
    detail::fail("TargetTracker::push_frame: image size changed from ", current_[0].width, "x", current_[0].height,
                 " to ", gray.cols, "x", gray.rows, " (call reset() first)");
  }
  std::swap(previous_, current_);
  std::swap(previous_built_, current_built_);
  has_previous_ = has_current_;
  // Both pyramids are sized on the first frame (or by reserve()), so that the second allocates
  // nothing either; for the previous frame's pyramid (the same size) this changes nothing.
  reserve(gray.cols, gray.rows);

  // Level 0: a copy, never a view of the caller's memory (a driver's reused buffer would
  // otherwise change the previous frame under the tracker).
  Level& base = current_[0];
  const auto row_bytes = static_cast<std::size_t>(gray.cols);
  for (int y = 0; y < gray.rows; ++y) std::memcpy(base.row(y), gray.ptr<std::uint8_t>(y), row_bytes);
  current_built_ = current_.size() <= 1;  // the levels above wait for a track() that needs them
  has_current_ = true;
}

int TargetTracker::levels_for(int width, int height) const {
  // Each level while both its sides exceed the window (a coarser level would hold little more
  // than one window).
  int levels = 1;
  for (int w = width, h = height; levels <= config_.pyramid_levels; ++levels) {
    w = (w + 1) / 2;
    h = (h + 1) / 2;
    if (w <= config_.window_px || h <= config_.window_px) break;
  }
  return levels;
}

void TargetTracker::reserve(int width, int height) {
  if (width <= 0 || height <= 0) {
    detail::fail("TargetTracker::reserve: the size ", width, "x", height, " must be positive");
  }
  const int levels = levels_for(width, height);
  shape(current_, width, height, levels);
  shape(previous_, width, height, levels);
  if (row_sums_.size() < static_cast<std::size_t>(width) + 4) row_sums_.resize(static_cast<std::size_t>(width) + 4);
}

void TargetTracker::build_levels(Pyramid& pyramid, bool& built) const {
  if (built) return;
  for (std::size_t l = 1; l < pyramid.size(); ++l) {
    const Level& below = pyramid[l - 1];
    Level& level = pyramid[l];
    pyramid_down(below.pixels, below.width, below.height, level.pixels, level.width, level.height, row_sums_);
  }
  built = true;
}

std::optional<Eigen::Vector2d> TargetTracker::flow(const Pyramid& from, const Pyramid& to,
                                                   const Eigen::Vector2d& p) const {
  const int n = config_.window_px;
  const int m = padded_width(n);  // row length of the window's arrays; columns n … m−1 padding
  const auto um = static_cast<std::size_t>(m);
  const double half = 0.5 * (n - 1);
  const double min_eigenvalue = kMinEigenvaluePerPixel * n * n;
  const double epsilon2 = config_.epsilon_px * config_.epsilon_px;
  Scratch& s = scratch_;
  const int top = static_cast<int>(std::min(from.size(), to.size())) - 1;

  Eigen::Vector2d guess = p;  // on the current level
  for (int l = top; l >= 0; --l) {
    const Level& I = from[static_cast<std::size_t>(l)];
    const Level& J = to[static_cast<std::size_t>(l)];
    const Eigen::Vector2d u = p * std::ldexp(1.0, -l);
    guess = l == top ? u : 2.0 * guess;

    // The window of I around u: its samples and their gradient. The samples are at
    // (x0 + i + a, y0 + j + b), i, j < n; they interpolate the pixels (x0 … x0 + n, y0 … y0 + n),
    // and the Scharr derivatives there read one pixel more each side.
    Window wi;
    if (!window_at(u.x() - half, u.y() - half, n, I.width, I.height, wi)) {
      if (l == 0) return std::nullopt;
      continue;
    }
    const int stride = m + kBlock;  // m + 3 needed; a multiple of kBlock converts faster
    const float* block = s.block.data();
    load_block(I.pixels.data(), I.width, I.height, wi.x0 - 1, wi.y0 - 1, stride, n + 3, s.block.data(),
               s.columns.data());
    // The derivatives at the grid points (x0 + c, y0 + r), c ≤ m, r ≤ n; zero off the image.
    const int c_lo = std::clamp(-wi.x0, 0, m + 1), c_hi = std::clamp(I.width - wi.x0, 0, m + 1);
    for (int r = 0; r <= n; ++r) {
      float* gx = s.grid_x.data() + static_cast<std::size_t>(r) * (um + 1);
      float* gy = s.grid_y.data() + static_cast<std::size_t>(r) * (um + 1);
      const int y = wi.y0 + r;
      if (y < 0 || y >= I.height) {
        std::fill(gx, gx + m + 1, 0.0f);
        std::fill(gy, gy + m + 1, 0.0f);
        continue;
      }
      const float* above = block + static_cast<std::ptrdiff_t>(r) * stride;  // row y − 1
      const float* middle = above + stride;
      const float* below = middle + stride;
      std::fill(gx, gx + c_lo, 0.0f);
      std::fill(gy, gy + c_lo, 0.0f);
      scharr_row(above + c_lo, middle + c_lo, below + c_lo, c_hi - c_lo, gx + c_lo, gy + c_lo);
      std::fill(gx + c_hi, gx + m + 1, 0.0f);
      std::fill(gy + c_hi, gy + m + 1, 0.0f);
    }
    float* sxx = s.sums.data();
    float* sxy = sxx + m;
    float* syy = sxy + m;
    std::fill(sxx, sxx + 3 * m, 0.0f);
    for (int j = 0; j < n; ++j) {
      const std::size_t o = static_cast<std::size_t>(j) * um;
      float* iv = s.patch.data() + o;
      float* ix = s.patch_x.data() + o;
      float* iy = s.patch_y.data() + o;
      const float* r0 = block + static_cast<std::ptrdiff_t>(j + 1) * stride + 1;
      interpolate_row(r0, r0 + stride, wi, m, iv);
      const float* g0 = s.grid_x.data() + static_cast<std::size_t>(j) * (um + 1);
      interpolate_row(g0, g0 + m + 1, wi, m, ix);
      g0 = s.grid_y.data() + static_cast<std::size_t>(j) * (um + 1);
      interpolate_row(g0, g0 + m + 1, wi, m, iy);
      std::fill(ix + n, ix + m, 0.0f);  // the padding has no gradient
      std::fill(iy + n, iy + m, 0.0f);
      gradient_row(ix, iy, m, sxx, sxy, syy);
    }
    const double gxx = total(sxx, m), gxy = total(sxy, m), gyy = total(syy, m);
    const double det = gxx * gyy - gxy * gxy;
    const double lambda_min = 0.5 * (gxx + gyy - std::sqrt((gxx - gyy) * (gxx - gyy) + 4.0 * gxy * gxy));
    if (!(lambda_min >= min_eigenvalue) || !(det > 0)) {  // textureless
      if (l == 0) return std::nullopt;
      continue;
    }

    // Newton–Raphson on the window of J at the guess.
    Eigen::Vector2d previous_step(0, 0);
    for (int k = 0; k < config_.max_iterations; ++k) {
      Window wj;
      if (!window_at(guess.x() - half, guess.y() - half, n, J.width, J.height, wj)) {
        if (l == 0) return std::nullopt;
        break;
      }
      const int jstride = m + kBlock;  // m + 1 needed
      load_block(J.pixels.data(), J.width, J.height, wj.x0, wj.y0, jstride, n + 1, s.block.data(), s.columns.data());
      float* sx = s.sums.data();
      float* sy = sx + m;
      std::fill(sx, sx + 2 * m, 0.0f);
      for (int j = 0; j < n; ++j) {
        const std::size_t o = static_cast<std::size_t>(j) * um;
        const float* r0 = s.block.data() + static_cast<std::ptrdiff_t>(j) * jstride;
        mismatch_row(r0, r0 + jstride, wj, s.patch.data() + o, s.patch_x.data() + o, s.patch_y.data() + o, m, sx, sy);
      }
      const double bx = total(sx, m), by = total(sy, m);
      const Eigen::Vector2d step((gyy * bx - gxy * by) / det, (gxx * by - gxy * bx) / det);
      guess += step;
      if (step.squaredNorm() <= epsilon2) break;
      if (k > 0 && std::abs(step.x() + previous_step.x()) < 0.01 && std::abs(step.y() + previous_step.y()) < 0.01) {
        guess -= 0.5 * step;  // oscillating: stop half-way
        break;
      }
      previous_step = step;
    }
  }
  return guess;
}

std::optional<Eigen::Vector2d> TargetTracker::track(const Eigen::Vector2d& previous_px) const {
  if (!has_previous_ || !has_current_) return std::nullopt;
  build_levels(previous_, previous_built_);
  build_levels(current_, current_built_);
  const int w = current_[0].width, h = current_[0].height;
  const std::optional<Eigen::Vector2d> to = flow(previous_, current_, previous_px);
  if (!to || !(to->x() >= 0 && to->y() >= 0 && to->x() <= w - 1 && to->y() <= h - 1)) return std::nullopt;
  if (config_.max_forward_backward_error_px > 0) {
    const std::optional<Eigen::Vector2d> back = flow(current_, previous_, *to);
    if (!back) return std::nullopt;
    const double limit = config_.max_forward_backward_error_px;
    if ((*back - previous_px).squaredNorm() > limit * limit) return std::nullopt;
  }
  return to;
}

}  // namespace depthavoid
