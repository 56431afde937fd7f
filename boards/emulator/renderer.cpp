// Scanline-free half-space rasterizer: for each triangle, walk its clipped bounding box and
// test barycentrics computed in double (vertices near the near plane project far off-screen,
// where float edge functions would crack). Attributes are interpolated as a/z over 1/z.
#include "boards/emulator/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace magpie::emu {
namespace {

std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Standard-normal quantile by bisection on the CDF (run once per Renderer).
float normal_quantile(double p) {
  double lo = -8, hi = 8;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return static_cast<float>(0.5 * (lo + hi));
}

Pose3 interpolate(const Pose3& a, const Pose3& b, double t) {
  const Eigen::Quaterniond qa(a.linear()), qb(b.linear());
  Pose3 p = Pose3::Identity();
  p.linear() = qa.slerp(t, qb).toRotationMatrix();
  p.translation() = (1 - t) * a.translation() + t * b.translation();
  return p;
}

// Bilinear, wrapping in u and v (floors and walls tile their texture).
inline void sample_bilinear(const img::Image8& tex, float u, float v, float out[3]) {
  const int tw = tex.width, th = tex.height;
  const float fx = (u - std::floor(u)) * tw - 0.5f;
  const float fy = (1.0f - (v - std::floor(v))) * th - 0.5f;
  const float flx = std::floor(fx), fly = std::floor(fy);
  const float ax = fx - flx, ay = fy - fly;
  int x0 = static_cast<int>(flx), y0 = static_cast<int>(fly);
  if (x0 < 0) x0 += tw;
  if (y0 < 0) y0 += th;
  if (x0 >= tw) x0 -= tw;
  if (y0 >= th) y0 -= th;
  const int x1 = x0 + 1 == tw ? 0 : x0 + 1, y1 = y0 + 1 == th ? 0 : y0 + 1;
  const std::uint8_t* r0 = tex.pixels.data() + static_cast<std::size_t>(y0) * tw * 3;
  const std::uint8_t* r1 = tex.pixels.data() + static_cast<std::size_t>(y1) * tw * 3;
  const float w00 = (1 - ax) * (1 - ay), w10 = ax * (1 - ay), w01 = (1 - ax) * ay, w11 = ax * ay;
  for (int c = 0; c < 3; ++c)
    out[c] = w00 * r0[3 * x0 + c] + w10 * r0[3 * x1 + c] + w01 * r1[3 * x0 + c] + w11 * r1[3 * x1 + c];
}

}  // namespace

Renderer::Renderer(const CameraModel& camera, std::size_t max_vertices)
    : cam_(camera), w_(camera.width), h_(camera.height) {
  const std::size_t n = static_cast<std::size_t>(w_) * h_;
  zbuf_.assign(n, std::numeric_limits<float>::infinity());
  ids_.assign(n, 0);
  frame_.assign(3 * n, 0.f);
  accum_.assign(3 * n, 0.f);
  cam_vertices_.resize(max_vertices);
  gauss_.resize(65536);
  for (int i = 0; i < 32768; ++i) {  // symmetric, so the noise has exactly zero mean
    gauss_[i] = normal_quantile((i + 0.5) / 65536.0);
    gauss_[65535 - i] = -gauss_[i];
  }
}

Status Renderer::render(const SceneView& view, const Pose3& camera_pose_world, std::uint8_t* out_rgb,
                        const RenderOptions& o) {
  if (!out_rgb) return Error::make(Err::bad_argument, "render: no output buffer");
  if (view.instances.size() >= 65535) return Error::make(Err::out_of_range, "render: too many instances");
  for (const auto& inst : view.instances) {
    if (!inst.asset) return Error::make(Err::bad_argument, "render: instance without an asset");
    if (inst.asset->mesh().vertices.size() > cam_vertices_.size())
      return Error::make(Err::pool_exhausted, "render: mesh '%s' has %zu vertices, renderer holds %zu",
                         inst.asset->mesh().name.c_str(), inst.asset->mesh().vertices.size(), cam_vertices_.size());
  }
  const float bg[3] = {o.background_black ? 0.f : view.sky[0], o.background_black ? 0.f : view.sky[1],
                       o.background_black ? 0.f : view.sky[2]};
  const int k = std::max(1, o.blur_samples);
  if (k == 1) {
    render_once(view, camera_pose_world, o.background_black);
    finish(out_rgb, o, 1.0f, bg, false);
    return ok_status();
  }
  std::fill(accum_.begin(), accum_.end(), 0.f);
  const std::size_t n = ids_.size();
  for (int s = 0; s < k; ++s) {
    render_once(view, interpolate(o.blur_from, camera_pose_world, (s + 1.0) / k), o.background_black);
    for (std::size_t i = 0; i < n; ++i) {
      const float* src = ids_[i] ? &frame_[3 * i] : bg;
      accum_[3 * i] += src[0], accum_[3 * i + 1] += src[1], accum_[3 * i + 2] += src[2];
    }
  }
  std::swap(accum_, frame_);  // finish() reads frame_; swapping vectors moves no memory
  finish(out_rgb, o, 1.0f / k, bg, true);
  std::swap(accum_, frame_);
  return ok_status();
}

void Renderer::render_once(const SceneView& view, const Pose3& camera_pose_world, bool background_black) {
  // frame_ is not cleared: finish() takes the background wherever ids_ is 0.
  std::fill(zbuf_.begin(), zbuf_.end(), std::numeric_limits<float>::infinity());
  std::fill(ids_.begin(), ids_.end(), 0);
  const Pose3 world_to_cam = camera_pose_world.inverse();
  Eigen::Vector3f light = view.light_dir.cast<float>();
  light = light.norm() > 0 ? Eigen::Vector3f(light.normalized()) : Eigen::Vector3f(0, 0, 1);
  for (std::size_t i = 0; i < view.instances.size(); ++i) {
    const RenderInstance& inst = view.instances[i];
    if (background_black && !inst.is_object) continue;
    draw_instance(inst, static_cast<std::uint16_t>(i + 1), world_to_cam, light, view);
  }
}

void Renderer::draw_instance(const RenderInstance& inst, std::uint16_t id, const Pose3& world_to_cam,
                             const Eigen::Vector3f& light, const SceneView& view) {
  const RenderAsset& asset = *inst.asset;
  const mesh::Mesh& m = asset.mesh();
  const Pose3 to_cam = world_to_cam * inst.pose;
  const Eigen::Matrix3f R = to_cam.linear().cast<float>();
  const Eigen::Vector3f t = to_cam.translation().cast<float>();
  for (std::size_t i = 0; i < m.vertices.size(); ++i) cam_vertices_[i] = R * m.vertices[i] + t;
  const Eigen::Matrix3f to_world = inst.pose.linear().cast<float>();
  const bool textured = m.textured();
  const auto& normals = asset.corner_normals();
  ClipVertex tri[3], poly[4];
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const auto& face = m.faces[f];
    const Eigen::Vector3f& a = cam_vertices_[face[0]];
    const Eigen::Vector3f& b = cam_vertices_[face[1]];
    const Eigen::Vector3f& c = cam_vertices_[face[2]];
    if (a.z() < kNear && b.z() < kNear && c.z() < kNear) continue;
    const bool front = (b - a).cross(c - a).dot(a) < 0;  // normal points at the camera centre
    if (!front && inst.cull_backfaces) continue;
    int inside = 0;
    for (int k = 0; k < 3; ++k) {
      tri[k].p = cam_vertices_[face[k]];
      inside += tri[k].p.z() >= kNear;
      if (textured) {
        const Eigen::Vector2f& uv = m.uvs[m.face_uvs[f][k]];
        tri[k].u = uv.x(), tri[k].v = uv.y();
      } else {
        tri[k].u = tri[k].v = 0;
      }
      Eigen::Vector3f n = to_world * normals[3 * f + k];
      if (!front) n = -n;  // an open surface seen from behind is lit on that side
      tri[k].shade = view.ambient + view.diffuse * std::max(0.f, n.dot(light));
    }
    if (inside == 3) {
      raster(tri, asset, textured, id);
      continue;
    }
    // Sutherland-Hodgman against z = kNear: one or two corners in front give 3 or 4 corners.
    int n = 0;
    for (int k = 0; k < 3; ++k) {
      const ClipVertex& p = tri[k];
      const ClipVertex& q = tri[(k + 1) % 3];
      const bool pin = p.p.z() >= kNear, qin = q.p.z() >= kNear;
      if (pin) poly[n++] = p;
      if (pin != qin) {
        const float s = (kNear - p.p.z()) / (q.p.z() - p.p.z());
        ClipVertex& r = poly[n++];
        r.p = p.p + s * (q.p - p.p);
        r.p.z() = kNear;
        r.u = p.u + s * (q.u - p.u);
        r.v = p.v + s * (q.v - p.v);
        r.shade = p.shade + s * (q.shade - p.shade);
      }
    }
    raster(poly, asset, textured, id);
    if (n == 4) {
      const ClipVertex second[3] = {poly[0], poly[2], poly[3]};
      raster(second, asset, textured, id);
    }
  }
}

void Renderer::raster(const ClipVertex* v, const RenderAsset& asset, bool textured, std::uint16_t id) {
  double sx[3], sy[3];
  float iz[3], uz[3], vz[3], shz[3];
  for (int k = 0; k < 3; ++k) {
    iz[k] = 1.0f / v[k].p.z();
    sx[k] = cam_.fx * static_cast<double>(v[k].p.x()) * iz[k] + cam_.cx;
    sy[k] = cam_.fy * static_cast<double>(v[k].p.y()) * iz[k] + cam_.cy;
    uz[k] = v[k].u * iz[k];
    vz[k] = v[k].v * iz[k];
    shz[k] = v[k].shade * iz[k];
  }
  const double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
  if (!(std::abs(area) > 1e-12)) return;
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({sx[0], sx[1], sx[2]}))));
  const int x1 = std::min(w_ - 1, static_cast<int>(std::floor(std::max({sx[0], sx[1], sx[2]}))));
  const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({sy[0], sy[1], sy[2]}))));
  const int y1 = std::min(h_ - 1, static_cast<int>(std::floor(std::max({sy[0], sy[1], sy[2]}))));
  if (x0 > x1 || y0 > y1) return;
  // Barycentric b_i = A_i x + B_i y + C_i (edge opposite corner i, divided by the area); the
  // covered span of each row is where all three are >= 0. Every attribute a/z is affine in
  // the image, so it steps by a constant per pixel along the span.
  double A[3], B[3], C[3];
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3, k = (i + 2) % 3;
    A[i] = -(sy[k] - sy[j]) / area;
    B[i] = (sx[k] - sx[j]) / area;
    C[i] = -A[i] * sx[j] - B[i] * sy[j];
  }
  auto plane = [&](const float* q, double& px, double& py, double& p0) {
    px = A[0] * q[0] + A[1] * q[1] + A[2] * q[2];
    py = B[0] * q[0] + B[1] * q[1] + B[2] * q[2];
    p0 = C[0] * q[0] + C[1] * q[1] + C[2] * q[2];
  };
  double izx, izy, iz0, ux, uy, u0, vx, vy, v0, shx, shy, sh0;
  plane(iz, izx, izy, iz0);
  plane(uz, ux, uy, u0);
  plane(vz, vx, vy, v0);
  plane(shz, shx, shy, sh0);
  // Mip level from this triangle's texels per pixel (one level per triangle; the floor and
  // walls are split into tiles so perspective does not stretch one triangle too far).
  const img::Image8* tex = nullptr;
  if (textured) {
    const float du1 = v[1].u - v[0].u, dv1 = v[1].v - v[0].v, du2 = v[2].u - v[0].u, dv2 = v[2].v - v[0].v;
    const img::Image8& base = asset.mip(0);
    const double texel_area = std::abs(du1 * dv2 - du2 * dv1) * base.width * base.height;
    int level = 0;
    if (texel_area > 0) {
      const double lod = 0.5 * std::log2(texel_area / std::abs(area));
      level = std::clamp(static_cast<int>(std::floor(lod)), 0, asset.mip_levels() - 1);
    }
    tex = &asset.mip(level);
  }
  const auto& col = asset.mesh().color;
  const float flat[3] = {static_cast<float>(col[0]), static_cast<float>(col[1]), static_cast<float>(col[2])};
  for (int y = y0; y <= y1; ++y) {
    double xs = x0, xe = x1;
    bool empty = false;
    for (int i = 0; i < 3; ++i) {
      const double r = B[i] * y + C[i];
      if (A[i] > 0) xs = std::max(xs, std::ceil(-r / A[i]));
      else if (A[i] < 0) xe = std::min(xe, std::floor(-r / A[i]));
      else if (r < 0) empty = true;
    }
    if (empty || xs > xe) continue;
    const int xa = static_cast<int>(xs), xb = static_cast<int>(xe);
    float invz = static_cast<float>(iz0 + izx * xa + izy * y);
    float uq = static_cast<float>(u0 + ux * xa + uy * y);
    float vq = static_cast<float>(v0 + vx * xa + vy * y);
    float sq = static_cast<float>(sh0 + shx * xa + shy * y);
    const float dinvz = static_cast<float>(izx), duq = static_cast<float>(ux), dvq = static_cast<float>(vx),
                dsq = static_cast<float>(shx);
    const std::size_t row = static_cast<std::size_t>(y) * w_;
    for (int x = xa; x <= xb; ++x, invz += dinvz, uq += duq, vq += dvq, sq += dsq) {
      const std::size_t i = row + x;
      const float z = 1.0f / invz;
      if (!(z < zbuf_[i]) || !(z > 0)) continue;
      zbuf_[i] = z;
      ids_[i] = id;
      const float shade = sq * z;
      float* out = &frame_[3 * i];
      if (tex) {
        float rgb[3];
        sample_bilinear(*tex, uq * z, vq * z, rgb);
        out[0] = rgb[0] * shade, out[1] = rgb[1] * shade, out[2] = rgb[2] * shade;
      } else {
        out[0] = flat[0] * shade, out[1] = flat[1] * shade, out[2] = flat[2] * shade;
      }
    }
  }
}

void Renderer::finish(std::uint8_t* out, const RenderOptions& o, float scale, const float* background,
                      bool blurred) const {
  const float gain = scale * o.exposure;
  const std::size_t n = static_cast<std::size_t>(w_) * h_;
  const bool noisy = o.noise_sigma > 0;
  const std::uint64_t seed = mix64(o.noise_seed ^ 0x6A09E667F3BCC909ull);
  for (std::size_t i = 0; i < n; ++i) {
    // With blur, frame_ holds the accumulated views (background included) everywhere.
    const float* src = blurred || ids_[i] != 0 ? &frame_[3 * i] : background;
    const bool covered = blurred ? (!o.background_black || src[0] + src[1] + src[2] > 0) : ids_[i] != 0;
    float r = src[0] * gain, g = src[1] * gain, b = src[2] * gain;
    // On a black background the empty pixels stay exactly black and the object's never are,
    // so the silhouette reads back exactly (with blur: the coverage of the last sub-view).
    if (noisy && (covered || !o.background_black)) {
      const std::uint64_t h = mix64(seed + i * 0x9E3779B97F4A7C15ull);
      r += o.noise_sigma * gauss_[h & 0xFFFF];
      g += o.noise_sigma * gauss_[(h >> 16) & 0xFFFF];
      b += o.noise_sigma * gauss_[(h >> 32) & 0xFFFF];
    }
    const float floor = o.background_black && covered ? 1.f : 0.f;
    out[3 * i + 0] = static_cast<std::uint8_t>(std::clamp(r + 0.5f, floor, 255.f));
    out[3 * i + 1] = static_cast<std::uint8_t>(std::clamp(g + 0.5f, floor, 255.f));
    out[3 * i + 2] = static_cast<std::uint8_t>(std::clamp(b + 0.5f, floor, 255.f));
  }
}

Pose3 look_at(const Vec3& eye, const Vec3& target, const Vec3& up) {
  const Vec3 z = (target - eye).normalized();
  Vec3 x = z.cross(up);
  if (x.norm() < 1e-9) x = z.cross(Vec3(0, 1, 0));
  x.normalize();
  const Vec3 y = z.cross(x);
  Pose3 p = Pose3::Identity();
  p.linear().col(0) = x;
  p.linear().col(1) = y;
  p.linear().col(2) = z;
  p.translation() = eye;
  return p;
}

}  // namespace magpie::emu
