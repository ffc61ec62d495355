// Which part of a 2D image a workgroup covers, for passes whose cost varies
// over the image: the cone tracer and the resolve. (The sector prefilter
// measured no gain, and the upsample lost 1.2×: its cost is even.) Include
// it after the shader's local_size declaration: gl_WorkGroupSize reads it,
// and reads (1, 1, 1) before it.
//
// llvmpipe cuts a dispatch into one contiguous run of workgroup indices
// (row-major) per thread, and does not rebalance: in row order one of two
// threads gets the sky at the top of the image and the other the floor, and
// the pass lasts as long as the floor's half (cone_trace at 640×360: 4.6 s
// with 2 threads, 5.8 s with 1; docs/cone_costs.md, "Rows out of order").
// Workgroup rows are therefore visited in a golden-ratio order: row y covers
// image row (y·s) mod R of R, with s ≈ 0.618·R coprime with R (a bijection),
// so any run of consecutive indices covers rows spread over the whole image.
// The pass pushes s (`passes::scattered_row_stride`, computed once on the
// CPU: a gcd loop here ran once per pixel).
// A GPU hands workgroups to its cores as they free up: the order changes
// nothing there but which workgroups run side by side; the pixels of one
// workgroup stay together.
#ifndef DIROCC_DISPATCH_ORDER_GLSL
#define DIROCC_DISPATCH_ORDER_GLSL

// The invocation's pixel: gl_GlobalInvocationID.xy with the workgroup's
// row scattered by `stride`. R is at most 16384 (the largest image), so
// y·s fits 32 bits.
uvec2 scattered_invocation(uint stride) {
    uvec2 group = uvec2(gl_WorkGroupID.x, (gl_WorkGroupID.y * stride) % gl_NumWorkGroups.y);
    return group * gl_WorkGroupSize.xy + gl_LocalInvocationID.xy;
}

#endif
