// Tree reduction of one float per invocation across a 1-D workgroup (size a power of two).
shared float kp_red[gl_WorkGroupSize.x];

float kp_workgroup_sum(float v) {
  const uint lid = gl_LocalInvocationID.x;
  kp_red[lid] = v;
  barrier();
  for (uint s = gl_WorkGroupSize.x / 2; s > 0; s >>= 1) {
    if (lid < s) kp_red[lid] += kp_red[lid + s];
    barrier();
  }
  float r = kp_red[0];
  barrier();  // kp_red may be reused right after
  return r;
}

float kp_workgroup_max(float v) {
  const uint lid = gl_LocalInvocationID.x;
  kp_red[lid] = v;
  barrier();
  for (uint s = gl_WorkGroupSize.x / 2; s > 0; s >>= 1) {
    if (lid < s) kp_red[lid] = max(kp_red[lid], kp_red[lid + s]);
    barrier();
  }
  float r = kp_red[0];
  barrier();
  return r;
}
