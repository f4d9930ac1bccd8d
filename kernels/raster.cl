/* raster.cl: the visibility pass.  Triangles are rasterised in homogeneous
 * window coordinates h = (x w, y w, w) (Olano and Greer's 2D homogeneous
 * rasterisation), which needs no clipping: a triangle crossing the eye plane
 * or behind the eye is tested exactly, and the near plane is a per-sample
 * depth test.  Stages: transform_vertices -> setup_triangles (edge functions,
 * tile rectangle) -> [host: prefix sum, stable sort by tile] -> rasterize
 * (one work-group per TILE x TILE tile, each work-item owns its pixel's
 * samples: no atomics, deterministic).
 *
 * Watertight: a shared edge's function is cross(h_a, h_b) in one triangle and
 * cross(h_b, h_a) in the other, exact negatives of each other as long as no
 * multiply-add is fused (FP_CONTRACT OFF); ties (a sample exactly on the
 * edge) go to the side the edge normal points into by a fixed rule.
 */
#pragma OPENCL FP_CONTRACT OFF

#ifndef TILE
#define TILE 16
#endif
#ifndef RASTER_SAMPLES
#define RASTER_SAMPLES 1
#endif

/* h = M (v, 1) row by row; M's rows: x w, y w, w, depth along the view axis. */
__kernel void transform_vertices(global const float *verts, int n, global const float *M,
                                 global float4 *hom)
{
    int i = get_global_id(0);
    if (i >= n) return;
    float x = verts[3 * i], y = verts[3 * i + 1], z = verts[3 * i + 2];
    float4 h;
    h.x = M[0] * x + M[1] * y + M[2] * z + M[3];
    h.y = M[4] * x + M[5] * y + M[6] * z + M[7];
    h.z = M[8] * x + M[9] * y + M[10] * z + M[11];
    h.w = M[12] * x + M[13] * y + M[14] * z + M[15];
    hom[i] = h;
}

inline float3 cross_exact(float3 a, float3 b)
{
    return (float3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

inline int clamp_tile(float v, int limit)
{
    return clamp((int)floor(clamp(v, -1.0f, (float)(limit * TILE + 1))) / TILE, 0, limit - 1);
}

/* Per triangle: the three oriented edge functions (w holds the opposite
 * vertex's depth), its tile rectangle and how many tiles that covers. */
__kernel void setup_triangles(global const float4 *hom, global const int *faces, int n_tri,
                              int n_tx, int n_ty, float near_depth, float wx0, float wy0,
                              global float4 *edges, global int4 *rect, global int *n_tiles)
{
    int t = get_global_id(0);
    if (t >= n_tri) return;
    float4 h0 = hom[faces[3 * t]], h1 = hom[faces[3 * t + 1]], h2 = hom[faces[3 * t + 2]];
    float3 e0 = cross_exact(h1.xyz, h2.xyz);
    float3 e1 = cross_exact(h2.xyz, h0.xyz);
    float3 e2 = cross_exact(h0.xyz, h1.xyz);
    float det = dot(h0.xyz, e0);
    int count = 0;
    int4 r = (int4)(0, 0, -1, -1);
    int in_front = (h0.w > near_depth) || (h1.w > near_depth) || (h2.w > near_depth);
    if (det != 0.0f && isfinite(det) && in_front) {
        float sgn = det > 0.0f ? 1.0f : -1.0f; /* orient the edges inwards */
        edges[3 * t] = (float4)(sgn * e0, h0.w);
        edges[3 * t + 1] = (float4)(sgn * e1, h1.w);
        edges[3 * t + 2] = (float4)(sgn * e2, h2.w);
        if (h0.z > 0.0f && h1.z > 0.0f && h2.z > 0.0f) {
            /* window coordinates relative to the rendered region's corner (wx0, wy0) */
            float x0 = h0.x / h0.z - wx0, x1 = h1.x / h1.z - wx0, x2 = h2.x / h2.z - wx0;
            float y0 = h0.y / h0.z - wy0, y1 = h1.y / h1.z - wy0, y2 = h2.y / h2.z - wy0;
            float xmin = fmin(x0, fmin(x1, x2)) - 0.01f, xmax = fmax(x0, fmax(x1, x2)) + 0.01f;
            float ymin = fmin(y0, fmin(y1, y2)) - 0.01f, ymax = fmax(y0, fmax(y1, y2)) + 0.01f;
            if (xmax >= 0.0f && ymax >= 0.0f && xmin < (float)(n_tx * TILE) && ymin < (float)(n_ty * TILE))
                r = (int4)(clamp_tile(xmin, n_tx), clamp_tile(ymin, n_ty), clamp_tile(xmax, n_tx),
                           clamp_tile(ymax, n_ty));
        } else if (h0.z > 0.0f || h1.z > 0.0f || h2.z > 0.0f) {
            r = (int4)(0, 0, n_tx - 1, n_ty - 1); /* crosses the eye plane: every tile */
        }
        if (r.z >= r.x && r.w >= r.y) count = (r.z - r.x + 1) * (r.w - r.y + 1);
    }
    rect[t] = r;
    n_tiles[t] = count;
}

/* Each triangle writes (tile, triangle) pairs at its prefix-sum offset. */
__kernel void scatter_tiles(global const int4 *rect, global const int *first, int n_tri, int n_tx,
                            global int *pair_tile, global int *pair_tri)
{
    int t = get_global_id(0);
    if (t >= n_tri) return;
    int4 r = rect[t];
    int k = first[t];
    for (int ty = r.y; ty <= r.w; ++ty)
        for (int tx = r.x; tx <= r.z; ++tx) {
            pair_tile[k] = ty * n_tx + tx;
            pair_tri[k] = t;
            ++k;
        }
}

/* Edge test with the tie rule: on the edge, inside iff the edge normal points
 * to +x (or, vertical edge... to +y), so exactly one of two neighbours wins. */
inline int edge_inside(float s, float4 e)
{
    return s > 0.0f || (s == 0.0f && (e.x > 0.0f || (e.x == 0.0f && e.y > 0.0f)));
}

__kernel void rasterize(global const int *tile_first, global const int *tile_tris,
                        global const float4 *edges, global const float *offsets,
                        int sample_base, int n_samples_total, float near_depth, int W, int H,
                        int wx0, int wy0, global int *vis
#ifdef COUNT_COVERAGE
                        , global int *coverage
#endif
                        )
{
    /* window pixel (y upwards) of the full image; the region (W x H) starts at (wx0, wy0),
     * so a tile of a larger image tests exactly the same sample positions */
    int lx = get_global_id(0), ly = get_global_id(1);
    int px = wx0 + lx, py = wy0 + ly;
    int n_tx = get_num_groups(0);
    int tile = get_group_id(1) * n_tx + get_group_id(0);
    float sx[RASTER_SAMPLES], sy[RASTER_SAMPLES], best[RASTER_SAMPLES];
    int id[RASTER_SAMPLES];
#ifdef COUNT_COVERAGE
    int hits[RASTER_SAMPLES];
#endif
    for (int s = 0; s < RASTER_SAMPLES; ++s) {
        sx[s] = (float)px + offsets[2 * (sample_base + s)];
        sy[s] = (float)py + offsets[2 * (sample_base + s) + 1];
        best[s] = INFINITY;
        id[s] = -1;
#ifdef COUNT_COVERAGE
        hits[s] = 0;
#endif
    }
    int end = tile_first[tile + 1];
    for (int k = tile_first[tile]; k < end; ++k) {
        int t = tile_tris[k];
        float4 e0 = edges[3 * t], e1 = edges[3 * t + 1], e2 = edges[3 * t + 2];
        for (int s = 0; s < RASTER_SAMPLES; ++s) {
            float s0 = e0.x * sx[s] + e0.y * sy[s] + e0.z;
            float s1 = e1.x * sx[s] + e1.y * sy[s] + e1.z;
            float s2 = e2.x * sx[s] + e2.y * sy[s] + e2.z;
            if (!(edge_inside(s0, e0) && edge_inside(s1, e1) && edge_inside(s2, e2))) continue;
            float sum = s0 + s1 + s2;
            if (!(sum > 0.0f)) continue;
            float depth = (s0 * e0.w + s1 * e1.w + s2 * e2.w) / sum;
            if (!(depth > near_depth)) continue;
#ifdef COUNT_COVERAGE
            hits[s] += 1;
#endif
            if (depth < best[s]) { best[s] = depth; id[s] = t; }
        }
    }
    if (lx >= W || ly >= H) return;
    int pix = (H - 1 - ly) * W + lx; /* image rows run downwards */
    for (int s = 0; s < RASTER_SAMPLES; ++s) {
        vis[pix * n_samples_total + sample_base + s] = id[s];
#ifdef COUNT_COVERAGE
        coverage[pix * n_samples_total + sample_base + s] = hits[s];
#endif
    }
}
