// The tangent frame of design.md §3 — the GLSL twin of
// src/hemisphere/frame.rs (same formula, same fallback; tests/frame.rs
// compares the two). Local (x, y, z) ↦ world (t, b, n).
#ifndef DIROCC_FRAME_GLSL
#define DIROCC_FRAME_GLSL

// s² = n_x² + n_z² below which n counts as −Y (FRAME_EPS in Rust).
const float FRAME_EPS = 1e-20;

void tangent_frame(vec3 n, out vec3 t, out vec3 b) {
    float s2 = n.x * n.x + n.z * n.z;
    if (n.y < 0.0 && s2 < FRAME_EPS) {
        t = vec3(1.0, 0.0, 0.0);
        b = vec3(0.0, 0.0, 1.0);
        return;
    }
    // For n_y < 0, 1 + n_y = s² / (1 − n_y) without cancellation.
    float k = n.y >= 0.0 ? 1.0 / (1.0 + n.y) : (1.0 - n.y) / s2;
    t = vec3(1.0 - k * n.x * n.x, -n.x, -k * n.x * n.z);
    b = vec3(k * n.x * n.z, n.z, k * n.z * n.z - 1.0);
}

#endif
