// kernels/pose_math.glsl: the per-vertex math of the renderer's posed path, shared by
// shaders/pose_vertices.comp, shaders/pose_reduce.comp and the CPU backend (see
// prelude.glsl for the rules of the common subset).
//
// A vertex v of part k (canonical CAD frame) is posed by the part's affine map as
// V = A_k v + b_k, the map given by its three rows (A_k row r, b_k r). The reductions per
// item and part, with g_i = dE/dV_i the renderer's vertex gradient and (U_i, V_i) the
// projection of V_i by the full-resolution camera (fx, fy, cx, cy):
//   G  = sum_i g_i [v_i; 1]^T          so that dE/dA_k = G[:, 0:3], dE/db_k = G[:, 3]
//   JU = sum_i dU_i/dV_i [v_i; 1]^T    dU/dV = (fx / Z, 0, -fx X / Z^2)
//   JV = sum_i dV_i/dV_i [v_i; 1]^T    dV/dV = (0, fy / Z, -fy Y / Z^2)
//   SU = sum_i U_i, SV = sum_i V_i
// (the mask-centre term's value needs SU, SV; its gradient through the maps is
// du JU + dv JV, du and dv the term's derivatives by SU and SV, found on the host).

// One posed vertex. The operations are PRECISE (in this order, unfused), so that the CPU
// backend's float instantiation poses bit for bit as the shader does.
KERNEL real3 pose_point(real4 row0, real4 row1, real4 row2, real3 v) {
  PRECISE real x = row0.x * v.x + row0.y * v.y + row0.z * v.z + row0.w;
  PRECISE real y = row1.x * v.x + row1.y * v.y + row1.z * v.z + row1.w;
  PRECISE real z = row2.x * v.x + row2.y * v.y + row2.z * v.z + row2.w;
  return real3(x, y, z);
}

// The reductions of one part; 3x4 matrices as their rows.
struct PartSums {
  real4 g0;
  real4 g1;
  real4 g2;
  real4 u0;
  real4 u1;
  real4 u2;
  real4 v0;
  real4 v1;
  real4 v2;
  real2 uv;  // SU, SV
};

KERNEL PartSums part_sums_zero() {
  PartSums s;
  s.g0 = real4(real(0));
  s.g1 = real4(real(0));
  s.g2 = real4(real(0));
  s.u0 = real4(real(0));
  s.u1 = real4(real(0));
  s.u2 = real4(real(0));
  s.v0 = real4(real(0));
  s.v1 = real4(real(0));
  s.v2 = real4(real(0));
  s.uv = real2(real(0));
  return s;
}

// s += x with Kahan's compensation: c holds the low-order part the last additions lost
// (negated), so that a long sequential sum loses about one rounding instead of one per
// term. PRECISE keeps the GLSL compiler from reassociating or fusing these operations.
KERNEL void compensated_add(INOUT(real4) s, INOUT(real4) c, real4 x) {
  PRECISE real4 y = x - c;
  PRECISE real4 t = s + y;
  PRECISE real4 lost = (t - s) - y;
  c = lost;
  s = t;
}

// Adds vertex i's terms to s (compensation in c, both from part_sums_zero()): rest = v_i,
// posed = V_i, g = g_i, camera = (fx, fy, cx, cy). part_sums_finish(s, c) gives the sums.
KERNEL void part_sums_add_vertex(INOUT(PartSums) s, INOUT(PartSums) c, real3 rest, real3 posed,
                                 real3 g, real4 camera) {
  real4 h = real4(rest.x, rest.y, rest.z, real(1));  // [v; 1]
  real inv_z = real(1) / posed.z;
  real fx_z = camera.x * inv_z;
  real fy_z = camera.y * inv_z;
  compensated_add(s.g0, c.g0, g.x * h);
  compensated_add(s.g1, c.g1, g.y * h);
  compensated_add(s.g2, c.g2, g.z * h);
  // dU/dV = (fx / Z, 0, -fx X / Z^2); dV/dV = (0, fy / Z, -fy Y / Z^2).
  compensated_add(s.u0, c.u0, fx_z * h);
  compensated_add(s.u2, c.u2, -(fx_z * posed.x * inv_z) * h);
  compensated_add(s.v1, c.v1, fy_z * h);
  compensated_add(s.v2, c.v2, -(fy_z * posed.y * inv_z) * h);
  real4 uv = real4(fx_z * posed.x + camera.z, fy_z * posed.y + camera.w, real(0), real(0));
  real4 uv_sum = real4(s.uv.x, s.uv.y, real(0), real(0));
  real4 uv_comp = real4(c.uv.x, c.uv.y, real(0), real(0));
  compensated_add(uv_sum, uv_comp, uv);
  s.uv = real2(uv_sum.x, uv_sum.y);
  c.uv = real2(uv_comp.x, uv_comp.y);
}

// a + b, member by member (the tree steps of the device reduction).
KERNEL PartSums part_sums_plus(PartSums a, PartSums b) {
  PartSums s;
  s.g0 = a.g0 + b.g0;
  s.g1 = a.g1 + b.g1;
  s.g2 = a.g2 + b.g2;
  s.u0 = a.u0 + b.u0;
  s.u1 = a.u1 + b.u1;
  s.u2 = a.u2 + b.u2;
  s.v0 = a.v0 + b.v0;
  s.v1 = a.v1 + b.v1;
  s.v2 = a.v2 + b.v2;
  s.uv = a.uv + b.uv;
  return s;
}

// The compensated sums: s minus the (negated) low-order part c still holds.
KERNEL PartSums part_sums_finish(PartSums s, PartSums c) {
  PartSums r;
  r.g0 = s.g0 - c.g0;
  r.g1 = s.g1 - c.g1;
  r.g2 = s.g2 - c.g2;
  r.u0 = s.u0 - c.u0;
  r.u1 = s.u1 - c.u1;
  r.u2 = s.u2 - c.u2;
  r.v0 = s.v0 - c.v0;
  r.v1 = s.v1 - c.v1;
  r.v2 = s.v2 - c.v2;
  r.uv = s.uv - c.uv;
  return r;
}
