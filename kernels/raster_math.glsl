// kernels/raster_math.glsl: the per-face and per-pixel math of the soft silhouette
// renderer, shared by the Vulkan shaders and the CPU backend (see prelude.glsl for the
// rules of the common subset). Semantics follow PyTorch3D's SoftSilhouetteShader as the
// D3D-HOI reference uses it; the conventions are documented in include/hoifit/raster.hpp.
//
// Units: 2D positions are mask pixels (pixel (i, j) has its centre at (i + 0.5, j + 0.5));
// distances are squared and converted to PyTorch3D's NDC units by ndc_scale2 =
// (2 / min(W, H))^2.

// Faces with a vertex at z <= Z_EPS, or with twice-area <= AREA_EPS (NDC^2), are skipped;
// so are faces with a projected coordinate beyond MAX_PIXEL (or not finite: a vertex a hair
// in front of the camera plane). Below that, a face with a far vertex is kept, but its
// float distances lose accuracy as the vertex goes farther: in a review's probe (a 256 px
// mask, one vertex off screen) the two backends' S parted by 3e-4 with the vertex 1e5 px
// away and 5e-3 at 9e5 px, against ~1e-6 for faces in view; an object in front of the
// camera keeps its vertices within a few image sizes of it.
const real Z_EPS = real(1e-8);
const real AREA_EPS = real(1e-8);
const real MAX_PIXEL = real(1e6);

// Perspective projection of a camera-frame point (OpenCV: x right, y down, z forward):
// returns (u, v, z) with u = fx x / z + cx, v = fy y / z + cy. K = (fx, fy, cx, cy).
KERNEL real3 project_point(real3 p, real4 K) {
  return real3(K.x * p.x / p.z + K.z, K.y * p.y / p.z + K.w, p.z);
}

// Twice the signed area of (a, b, c), positive when counter-clockwise in a y-up frame.
KERNEL real edge_function(real2 a, real2 b, real2 p) {
  return (p.x - a.x) * (b.y - a.y) - (p.y - a.y) * (b.x - a.x);
}

// The per-face constants of the distance computation, set up once per face (face_geom) and
// used for every pixel: the 2D vertices, 1/|edge|^2 of the edges (v0,v1), (v1,v2), (v2,v0)
// (0 for a zero-length edge) and the sign of the face's signed area.
struct FaceGeom {
  real2 v0;
  real2 v1;
  real2 v2;
  real3 inv_len2;
  real orient;
  // Edge i's line as h_i(p) = nx[i] p.x + ny[i] p.y + c[i], the signed distance in pixels,
  // positive outside the face (for row_span).
  real3 nx;
  real3 ny;
  real3 c;
};

KERNEL real inverse_or_zero(real x) { return x > real(0) ? real(1) / x : real(0); }

// Outward unit normal and offset of the line through a, b (orient: sign of the face area).
KERNEL real3 edge_line(real2 a, real2 b, real orient) {
  real2 e = b - a;
  real inv = inverse_or_zero(sqrt(dot(e, e))) * orient;
  real nx = -e.y * inv;
  real ny = e.x * inv;
  return real3(nx, ny, -(nx * a.x + ny * a.y));
}

KERNEL FaceGeom face_geom(real2 v0, real2 v1, real2 v2) {
  FaceGeom g;
  g.v0 = v0;
  g.v1 = v1;
  g.v2 = v2;
  g.inv_len2 = real3(inverse_or_zero(dot(v1 - v0, v1 - v0)), inverse_or_zero(dot(v2 - v1, v2 - v1)),
                     inverse_or_zero(dot(v0 - v2, v0 - v2)));
  g.orient = edge_function(v0, v1, v2) < real(0) ? real(-1) : real(1);
  real3 l0 = edge_line(v0, v1, g.orient);
  real3 l1 = edge_line(v1, v2, g.orient);
  real3 l2 = edge_line(v2, v0, g.orient);
  g.nx = real3(l0.x, l1.x, l2.x);
  g.ny = real3(l0.y, l1.y, l2.y);
  g.c = real3(l0.z, l1.z, l2.z);
  return g;
}

// Narrows [lo, hi] to the x where h(x) = nx x + rest <= r.
KERNEL void clip_to_line(real nx, real rest, real r, INOUT(real) lo, INOUT(real) hi) {
  if (nx > real(0)) hi = min(hi, (r - rest) / nx);
  else if (nx < real(0)) lo = max(lo, (r - rest) / nx);
  else if (rest > r) hi = lo - real(1);  // the whole row is beyond the line
}

// The x range of row y within which a point can be within r pixels of the face: outside
// it, p is farther than r beyond some edge's line, hence farther than r from the face.
// Returns lo > hi when the row misses.
KERNEL real2 row_span(FaceGeom g, real y, real r) {
  real lo = real(-3.0e38);
  real hi = real(3.0e38);
  clip_to_line(g.nx.x, g.ny.x * y + g.c.x, r, lo, hi);
  clip_to_line(g.nx.y, g.ny.y * y + g.c.y, r, lo, hi);
  clip_to_line(g.nx.z, g.ny.z * y + g.c.z, r, lo, hi);
  return real2(lo, hi);
}

// Squared distance from p to the segment a-b; t is the clamped projection parameter and
// qp = q - p, q = a + t (b - a) the nearest point.
KERNEL real segment_distance2(real2 p, real2 a, real2 b, real inv_len2, OUT(real) t, OUT(real2) qp) {
  real2 ab = b - a;
  t = clamp(dot(p - a, ab) * inv_len2, real(0), real(1));
  qp = a + t * ab - p;
  return dot(qp, qp);
}

// True when p lies strictly inside the face, whatever its winding.
KERNEL bool strictly_inside(real2 p, FaceGeom g) {
  bool a = edge_function(g.v1, g.v2, p) * g.orient > real(0);
  bool b = edge_function(g.v2, g.v0, p) * g.orient > real(0);
  bool c = edge_function(g.v0, g.v1, p) * g.orient > real(0);
  return a && b && c;
}

// Inside or on the boundary (hard coverage at pixel centres).
KERNEL bool covers(real2 p, real2 v0, real2 v1, real2 v2) {
  real w0 = edge_function(v1, v2, p);
  real w1 = edge_function(v2, v0, p);
  real w2 = edge_function(v0, v1, p);
  return (w0 >= real(0) && w1 >= real(0) && w2 >= real(0)) ||
         (w0 <= real(0) && w1 <= real(0) && w2 <= real(0));
}

// Where p is relative to a face: the squared distance (pixels^2) to its nearest edge,
// which edge (0 = (v0,v1), 1 = (v1,v2), 2 = (v2,v0); ties go to the lower number), the
// parameter t of the nearest point q on it, qp = q - p, and whether p is strictly inside.
struct EdgeHit {
  real d;
  int edge;
  real t;
  real2 qp;
  bool inside;
};

KERNEL EdgeHit nearest_edge(real2 p, FaceGeom g) {
  real t0;
  real t1;
  real t2;
  real2 q0;
  real2 q1;
  real2 q2;
  real d0 = segment_distance2(p, g.v0, g.v1, g.inv_len2.x, t0, q0);
  real d1 = segment_distance2(p, g.v1, g.v2, g.inv_len2.y, t1, q1);
  real d2 = segment_distance2(p, g.v2, g.v0, g.inv_len2.z, t2, q2);
  // Selects rather than branches (the CPU backend's pixel loops vectorise).
  bool c1 = d1 < d0;
  bool c2 = d2 < (c1 ? d1 : d0);
  EdgeHit h;
  h.d = c2 ? d2 : (c1 ? d1 : d0);
  h.edge = c2 ? 2 : (c1 ? 1 : 0);
  h.t = c2 ? t2 : (c1 ? t1 : t0);
  h.qp = real2(c2 ? q2.x : (c1 ? q1.x : q0.x), c2 ? q2.y : (c1 ? q1.y : q0.y));
  h.inside = strictly_inside(p, g);
  return h;
}

// Signed squared distance in pixels^2: negative strictly inside.
KERNEL real signed_distance2(EdgeHit h) { return h.inside ? -h.d : h.d; }
KERNEL real signed_distance2(real2 p, FaceGeom g) { return signed_distance2(nearest_edge(p, g)); }

// Adds upstream * d(signed_distance2)/d(v0, v1, v2) to g0, g1, g2, for p's EdgeHit h. The
// squared distance to the nearest point q = a + t (b - a) of the nearest edge (a, b) has
// d/da = -2 (p - q)(1 - t) and d/db = -2 (p - q) t (t is stationary or clamped, so it
// contributes nothing). Edge 0 is (v0, v1), 1 is (v1, v2), 2 is (v2, v0). Written with
// scalar selects (the CPU backend's pixel loops vectorise).
KERNEL void signed_distance2_grad(EdgeHit h, real upstream, INOUT(real2) g0, INOUT(real2) g1,
                                  INOUT(real2) g2) {
  real s = h.inside ? -upstream : upstream;
  real2 r = h.qp * (real(2) * s);  // = -2 (p - q) * s
  real ta = real(1) - h.t;
  g0 += r * (h.edge == 0 ? ta : (h.edge == 2 ? h.t : real(0)));
  g1 += r * (h.edge == 1 ? ta : (h.edge == 0 ? h.t : real(0)));
  g2 += r * (h.edge == 2 ? ta : (h.edge == 1 ? h.t : real(0)));
}

// D = sigmoid(-d / sigma) and its complement 1 - D, both without overflow or cancellation:
// with e = exp(-|x|) <= 1, the larger of the two is 1 / (1 + e) and the smaller e / (1 + e).
KERNEL void soft_probability(real d, real inv_sigma, OUT(real) D, OUT(real) Dc) {
  real x = -d * inv_sigma;
  real e = exp(-abs(x));
  real big = real(1) / (real(1) + e);
  real small = e * big;
  D = x >= real(0) ? big : small;
  Dc = x >= real(0) ? small : big;
}

// The per-pixel mask loss and its derivative dloss/dS. S silhouette, M target.
KERNEL real pixel_loss(real S, real M, uint loss, OUT(real) dloss) {
  real w = real(1);
  if (loss == 0u) w = (S > real(0) ? real(0.3) : real(0)) + real(0.6) * M + real(0.1);
  real r = S - M;
  dloss = real(2) * w * r;
  return w * r * r;
}

// Whether a projected face takes part: every z > Z_EPS, coordinates within MAX_PIXEL and
// twice-area in NDC^2 above AREA_EPS (NaN and inf fail every test).
KERNEL bool face_takes_part(real3 q0, real3 q1, real3 q2, real ndc_scale2) {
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
KERNEL bool face_pixel_rect(real3 q0, real3 q1, real3 q2, real ndc_scale2, real blur_pixels,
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
KERNEL real3 projection_grad(real3 p, real4 K, real2 g) {
  real iz = real(1) / p.z;
  real gx = g.x * K.x * iz;
  real gy = g.y * K.y * iz;
  return real3(gx, gy, -(gx * p.x + gy * p.y) * iz);
}

// Perspective-correct depth at p of the face with projected vertices v0..v2 and camera
// depths z0..z2 (screen barycentrics l_i, z = 1 / sum(l_i / z_i)).
KERNEL real perspective_depth(real2 p, real2 v0, real2 v1, real2 v2, real z0, real z1, real z2) {
  real area = edge_function(v0, v1, v2);
  real l0 = edge_function(v1, v2, p) / area;
  real l1 = edge_function(v2, v0, p) / area;
  real l2 = real(1) - l0 - l1;
  return real(1) / (l0 / z0 + l1 / z1 + l2 / z2);
}
