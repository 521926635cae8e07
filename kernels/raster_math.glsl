// kernels/raster_math.glsl: the per-face and per-pixel math of the soft silhouette
// renderer, shared by the Vulkan shaders and the CPU backend (see prelude.glsl for the
// rules of the common subset). Semantics follow PyTorch3D's SoftSilhouetteShader as the
// D3D-HOI reference uses it; the conventions are documented in include/hoifit/raster.hpp.
//
// Units: 2D positions are mask pixels (pixel (i, j) has its centre at (i + 0.5, j + 0.5));
// distances are squared and converted to PyTorch3D's NDC units by ndc_scale2 =
// (2 / min(W, H))^2.

// Faces with a vertex at z <= Z_EPS, or with twice-area <= AREA_EPS (NDC^2), are skipped;
// so are faces with a projected coordinate beyond MAX_PIXEL (or not finite), where float
// distances are meaningless anyway (a vertex a hair in front of the camera plane).
const real Z_EPS = real(1e-8);
const real AREA_EPS = real(1e-8);
const real MAX_PIXEL = real(1e6);

// Perspective projection of a camera-frame point (OpenCV: x right, y down, z forward):
// returns (u, v, z) with u = fx x / z + cx, v = fy y / z + cy. K = (fx, fy, cx, cy).
real3 project_point(real3 p, real4 K) {
  return real3(K.x * p.x / p.z + K.z, K.y * p.y / p.z + K.w, p.z);
}

// Twice the signed area of (a, b, c), positive when counter-clockwise in a y-up frame.
real edge_function(real2 a, real2 b, real2 p) {
  return (p.x - a.x) * (b.y - a.y) - (p.y - a.y) * (b.x - a.x);
}

// Squared distance from p to the segment a-b; t is the clamped projection parameter.
real segment_distance2(real2 p, real2 a, real2 b, OUT(real) t) {
  real2 ab = b - a;
  real len2 = dot(ab, ab);
  t = real(0);
  if (len2 > real(0)) t = clamp(dot(p - a, ab) / len2, real(0), real(1));
  real2 q = a + t * ab - p;
  return dot(q, q);
}

// True when p lies strictly inside triangle (v0, v1, v2), whatever its winding.
bool strictly_inside(real2 p, real2 v0, real2 v1, real2 v2) {
  real w0 = edge_function(v1, v2, p);
  real w1 = edge_function(v2, v0, p);
  real w2 = edge_function(v0, v1, p);
  return (w0 > real(0) && w1 > real(0) && w2 > real(0)) ||
         (w0 < real(0) && w1 < real(0) && w2 < real(0));
}

// Inside or on the boundary (hard coverage at pixel centres).
bool covers(real2 p, real2 v0, real2 v1, real2 v2) {
  real w0 = edge_function(v1, v2, p);
  real w1 = edge_function(v2, v0, p);
  real w2 = edge_function(v0, v1, p);
  return (w0 >= real(0) && w1 >= real(0) && w2 >= real(0)) ||
         (w0 <= real(0) && w1 <= real(0) && w2 <= real(0));
}

// The nearest edge of the triangle to p: 0 = (v0,v1), 1 = (v1,v2), 2 = (v2,v0); ties go
// to the lower number. Returns the squared distance (pixels^2) and the edge's t.
real nearest_edge(real2 p, real2 v0, real2 v1, real2 v2, OUT(int) edge, OUT(real) t) {
  real t0;
  real t1;
  real t2;
  real d0 = segment_distance2(p, v0, v1, t0);
  real d1 = segment_distance2(p, v1, v2, t1);
  real d2 = segment_distance2(p, v2, v0, t2);
  edge = 0;
  t = t0;
  real d = d0;
  if (d1 < d) { d = d1; edge = 1; t = t1; }
  if (d2 < d) { d = d2; edge = 2; t = t2; }
  return d;
}

// Signed squared distance from p to the triangle in pixels^2: negative strictly inside.
real signed_distance2(real2 p, real2 v0, real2 v1, real2 v2) {
  int edge;
  real t;
  real d = nearest_edge(p, v0, v1, v2, edge, t);
  return strictly_inside(p, v0, v1, v2) ? -d : d;
}

// Adds upstream * d(signed_distance2)/d(v0, v1, v2) to g0, g1, g2. The squared distance
// to the nearest point q = a + t (b - a) of the nearest edge has d/da = -2 (p - q)(1 - t)
// and d/db = -2 (p - q) t (t is stationary or clamped, so it contributes nothing).
void signed_distance2_grad(real2 p, real2 v0, real2 v1, real2 v2, real upstream,
                           INOUT(real2) g0, INOUT(real2) g1, INOUT(real2) g2) {
  int edge;
  real t;
  nearest_edge(p, v0, v1, v2, edge, t);
  real s = strictly_inside(p, v0, v1, v2) ? -upstream : upstream;
  real2 a = edge == 0 ? v0 : (edge == 1 ? v1 : v2);
  real2 b = edge == 0 ? v1 : (edge == 1 ? v2 : v0);
  real2 r = (a + t * (b - a) - p) * (real(2) * s);  // = -2 (p - q) * s
  real2 ga = r * (real(1) - t);
  real2 gb = r * t;
  if (edge == 0) { g0 += ga; g1 += gb; }
  else if (edge == 1) { g1 += ga; g2 += gb; }
  else { g2 += ga; g0 += gb; }
}

// D = sigmoid(-d / sigma) and its complement 1 - D, both without overflow or cancellation.
void soft_probability(real d, real inv_sigma, OUT(real) D, OUT(real) Dc) {
  real x = -d * inv_sigma;
  if (x >= real(0)) {
    real e = exp(-x);
    D = real(1) / (real(1) + e);
    Dc = e / (real(1) + e);
  } else {
    real e = exp(x);
    D = e / (real(1) + e);
    Dc = real(1) / (real(1) + e);
  }
}

// The per-pixel mask loss and its derivative dloss/dS. S silhouette, M target.
real pixel_loss(real S, real M, uint loss, OUT(real) dloss) {
  real w = real(1);
  if (loss == 0u) w = (S > real(0) ? real(0.3) : real(0)) + real(0.6) * M + real(0.1);
  real r = S - M;
  dloss = real(2) * w * r;
  return w * r * r;
}

// Whether a projected face takes part: every z > Z_EPS, coordinates within MAX_PIXEL and
// twice-area in NDC^2 above AREA_EPS (NaN and inf fail every test).
bool face_takes_part(real3 q0, real3 q1, real3 q2, real ndc_scale2) {
  if (!(q0.z > Z_EPS && q1.z > Z_EPS && q2.z > Z_EPS)) return false;
  real extent = max(max(max(abs(q0.x), abs(q0.y)), max(abs(q1.x), abs(q1.y))),
                    max(abs(q2.x), abs(q2.y)));
  if (!(extent < MAX_PIXEL)) return false;
  real2 a = real2(q0.x, q0.y);
  real2 b = real2(q1.x, q1.y);
  real2 c = real2(q2.x, q2.y);
  return abs(edge_function(a, b, c)) * ndc_scale2 > AREA_EPS;
}

// Face setup: whether the face takes part and its conservative pixel rectangle, inclusive,
// clamped to the image: every pixel whose centre lies within blur_pixels of the face's 2D
// bounding box. An empty rectangle (min > max) means the face is skipped or off screen.
bool face_pixel_rect(real3 q0, real3 q1, real3 q2, real ndc_scale2, real blur_pixels,
                     int width, int height, OUT(ivec2) rmin, OUT(ivec2) rmax) {
  rmin = ivec2(0, 0);
  rmax = ivec2(-1, -1);
  if (!face_takes_part(q0, q1, q2, ndc_scale2)) return false;
  real2 a = real2(q0.x, q0.y);
  real2 b = real2(q1.x, q1.y);
  real2 c = real2(q2.x, q2.y);
  real lox = min(a.x, min(b.x, c.x)) - blur_pixels;
  real hix = max(a.x, max(b.x, c.x)) + blur_pixels;
  real loy = min(a.y, min(b.y, c.y)) - blur_pixels;
  real hiy = max(a.y, max(b.y, c.y)) + blur_pixels;
  // Pixel i is in when lo <= i + 0.5 <= hi. Clamp in real first: no int overflow.
  real w = real(width);
  real h = real(height);
  lox = clamp(ceil(lox - real(0.5)), real(0), w);
  hix = clamp(floor(hix - real(0.5)), real(-1), w - real(1));
  loy = clamp(ceil(loy - real(0.5)), real(0), h);
  hiy = clamp(floor(hiy - real(0.5)), real(-1), h - real(1));
  rmin = ivec2(int(lox), int(loy));
  rmax = ivec2(int(hix), int(hiy));
  return rmin.x <= rmax.x && rmin.y <= rmax.y;
}

// The chain rule through the projection: given dE/du, dE/dv at a projected vertex, the
// gradient with respect to the camera-frame vertex p.
real3 projection_grad(real3 p, real4 K, real2 g) {
  real iz = real(1) / p.z;
  real gx = g.x * K.x * iz;
  real gy = g.y * K.y * iz;
  return real3(gx, gy, -(gx * p.x + gy * p.y) * iz);
}

// Perspective-correct depth at p of the face with projected vertices v0..v2 and camera
// depths z0..z2 (screen barycentrics l_i, z = 1 / sum(l_i / z_i)).
real perspective_depth(real2 p, real2 v0, real2 v1, real2 v2, real z0, real z1, real z2) {
  real area = edge_function(v0, v1, v2);
  real l0 = edge_function(v1, v2, p) / area;
  real l1 = edge_function(v2, v0, p) / area;
  real l2 = real(1) - l0 - l1;
  return real(1) / (l0 / z0 + l1 / z1 + l2 / z2);
}
