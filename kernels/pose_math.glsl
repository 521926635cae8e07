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

// One posed vertex.
KERNEL real3 pose_point(real4 row0, real4 row1, real4 row2, real3 v) {
  return real3(row0.x * v.x + row0.y * v.y + row0.z * v.z + row0.w,
               row1.x * v.x + row1.y * v.y + row1.z * v.z + row1.w,
               row2.x * v.x + row2.y * v.y + row2.z * v.z + row2.w);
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

// Adds vertex i's terms: rest = v_i, posed = V_i, g = g_i, camera = (fx, fy, cx, cy).
KERNEL void part_sums_add_vertex(INOUT(PartSums) s, real3 rest, real3 posed, real3 g,
                                 real4 camera) {
  real4 h = real4(rest.x, rest.y, rest.z, real(1));  // [v; 1]
  s.g0 += g.x * h;
  s.g1 += g.y * h;
  s.g2 += g.z * h;
  real inv_z = real(1) / posed.z;
  real fx_z = camera.x * inv_z;
  real fy_z = camera.y * inv_z;
  // dU/dV = (fx / Z, 0, -fx X / Z^2); dV/dV = (0, fy / Z, -fy Y / Z^2).
  s.u0 += fx_z * h;
  s.u2 -= (fx_z * posed.x * inv_z) * h;
  s.v1 += fy_z * h;
  s.v2 -= (fy_z * posed.y * inv_z) * h;
  s.uv += real2(fx_z * posed.x + camera.z, fy_z * posed.y + camera.w);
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
