// Shared by every kernel: buffer-device-address views of tensors and flat indexing over the 2-D
// grids that Context::grid() produces. Specialization constants 0-2 are the local size.
#extension GL_EXT_buffer_reference : require

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;

layout(buffer_reference, std430, buffer_reference_align = 4) buffer Floats { float v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) buffer Vec4s { vec4 v[]; };

// Index of this workgroup in a 1-D launch laid out as a 2-D grid.
uint kp_flat_group() { return gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x; }
// Index of this invocation in a 1-D launch of local_size_x-wide groups.
uint kp_flat_index() { return kp_flat_group() * gl_WorkGroupSize.x + gl_LocalInvocationID.x; }

layout(buffer_reference, std430, buffer_reference_align = 4) buffer Ints { int v[]; };
