// Shared by every shader (prepended to each module): the per-view globals, lighting, sky,
// fog, shadows, noise, and the output encoding (tone-mapped colour, label in alpha).
// `Globals` must match `src/camera/uniforms.rs` field for field.

struct Globals {
    clip_from_world: mat4x4<f32>,
    world_from_clip: mat4x4<f32>,
    light_clip_from_world: mat4x4<f32>,
    // xyz: the eye; or, when w = 1 (orthographic), the unit direction towards the viewer.
    eye: vec4<f32>,
    // x: pixel size per metre of distance; y: pixel size at any distance (m);
    // z: distance where the far fade begins (m); w: far distance (m).
    pixel: vec4<f32>,
    // xyz: unit vector towards the sun; w: fog density (1/m).
    sun_dir: vec4<f32>,
    // rgb: sun radiance; w: exposure.
    sun_colour: vec4<f32>,
    ambient: vec4<f32>,
    sky_zenith: vec4<f32>,
    // rgb: the sky at the horizon; w: how far down the image the sky is drawn (clip-space y).
    sky_horizon: vec4<f32>,
    // x: 1 to read the shadow map; y: depth bias; z: normal offset (m).
    shadow: vec4<f32>,
    // The lightmap's ground rectangle: x = west edge, y = north edge (m), z = 1/width,
    // w = 1/height (1/m); all 0 while it is being baked.
    lightmap: vec4<f32>,
    // ground, bank, water, broadleaf, conifer, birch, bark, bush
    palette: array<vec4<f32>, 8>,
};

@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;
@group(0) @binding(3) var noise_tex: texture_2d<f32>;
@group(0) @binding(4) var noise_sampler: sampler;
@group(0) @binding(5) var lightmap_tex: texture_2d<f32>;
@group(0) @binding(6) var lightmap_sampler: sampler;

const LABEL_SKY: f32 = 0.0;
const LABEL_WATER: f32 = 1.0;
const LABEL_GROUND: f32 = 2.0;
const LABEL_VEGETATION: f32 = 3.0;
const LABEL_BRANCH: f32 = 4.0;

const UP: vec3<f32> = vec3<f32>(0.0, 0.0, 1.0);

// No shader branches on a uniform alone (`if (is_ortho())`): lavapipe inlines the
// uniforms of such branches and compiles the shader again for every draw (a frame took
// ~100 ms without its disk cache, ~9 ms with it). Both sides are computed and `select`ed.
fn is_ortho() -> bool {
    return g.eye.w > 0.5;
}

// Unit vector from `p` towards the viewer.
fn to_viewer(p: vec3<f32>) -> vec3<f32> {
    return select(normalize(g.eye.xyz - p), g.eye.xyz, is_ortho());
}

fn view_distance(p: vec3<f32>) -> f32 {
    return select(distance(g.eye.xyz, p), 0.0, is_ortho());
}

// Size of one pixel at `p`, m.
fn pixel_size(p: vec3<f32>) -> f32 {
    return g.pixel.x * view_distance(p) + g.pixel.y;
}

// --- noise -------------------------------------------------------------------------------
// Fetches use explicit mip levels worked out per vertex and read the nearest level
// (`src/camera/noise.rs`): implicit derivatives and blending two levels cost a software
// rasteriser more.

// Four octaves of smooth noise in [0, 1], coarsest in r, each channel twice as fine as the
// one before; the pattern repeats every NOISE_TILE_M metres of `xy`.
const NOISE_TILE_M: f32 = 200.0;
const NOISE_TEXELS: f32 = 256.0;

fn noise_at(xy: vec2<f32>, lod: f32) -> vec4<f32> {
    return textureSampleLevel(noise_tex, noise_sampler, xy * (1.0 / NOISE_TILE_M), lod);
}

// The mip level for noise at `xy * scale` on a surface at `p` facing `n`, so that a texel
// is about a pixel (seen obliquely, a pixel covers more of the surface).
fn noise_lod(p: vec3<f32>, n: vec3<f32>, scale: f32) -> f32 {
    let facing = max(abs(dot(to_viewer(p), n)), 0.08);
    let footprint = pixel_size(p) / facing;
    let texel = NOISE_TILE_M / NOISE_TEXELS / scale;
    return clamp(log2(footprint / texel), 0.0, 8.0);
}

// Exposed radiance that the lightmap's 8 bits span (the tone curve is nearly flat above).
const GROUND_RANGE: f32 = 4.0;

// The lightmap's encoding of the ground's radiance: exposed, scaled to GROUND_RANGE and
// stored as its square root, so that dark ground keeps its precision.
fn ground_encode(radiance: vec3<f32>) -> vec3<f32> {
    return sqrt(clamp(radiance * (g.sun_colour.w / GROUND_RANGE), vec3<f32>(0.0), vec3<f32>(1.0)));
}

// The baked ground under `xy`: rgb the radiance of the lit ground (before the fine grain and
// the fog), a the sunlight reaching the ground (over the river: the water surface).
fn ground_at(xy: vec2<f32>) -> vec4<f32> {
    let uv = vec2<f32>((xy.x - g.lightmap.x) * g.lightmap.z, (g.lightmap.y - xy.y) * g.lightmap.w);
    let t = textureSampleLevel(lightmap_tex, lightmap_sampler, uv, 0.0);
    return vec4<f32>(t.rgb * t.rgb * (GROUND_RANGE / g.sun_colour.w), t.a);
}

// --- light -------------------------------------------------------------------------------

// 1 where the sun reaches `p` (with normal `n`), 0 in a shadow; 2×2 filtered.
fn sunlit(p: vec3<f32>, n: vec3<f32>) -> f32 {
    let q = g.light_clip_from_world * vec4<f32>(p + n * g.shadow.z, 1.0);
    let uv = vec2<f32>(q.x * 0.5 + 0.5, 0.5 - q.y * 0.5);
    let outside = uv.x <= 0.0 || uv.x >= 1.0 || uv.y <= 0.0 || uv.y >= 1.0 || q.z >= 1.0;
    let lit = textureSampleCompareLevel(shadow_map, shadow_sampler, uv, q.z - g.shadow.y);
    return select(lit, 1.0, outside || g.shadow.x < 0.5);
}

fn sky_light(n: vec3<f32>) -> vec3<f32> {
    return g.ambient.rgb * (0.6 + 0.4 * n.z);
}

fn sun_light(n: vec3<f32>, lit: f32) -> vec3<f32> {
    return g.sun_colour.rgb * max(dot(n, g.sun_dir.xyz), 0.0) * lit;
}

fn pow8(x: f32) -> f32 {
    let x2 = x * x;
    let x4 = x2 * x2;
    return x4 * x4;
}

// The haze colour towards `dir` (the sky at the horizon, brighter towards the sun).
fn haze_colour(dir: vec3<f32>) -> vec3<f32> {
    return g.sky_horizon.rgb + g.sun_colour.rgb * 0.22 * pow8(max(dot(dir, g.sun_dir.xyz), 0.0));
}

// Sky seen along the unit direction `dir` (below the horizon: the haze colour), without the
// sun's disc.
fn sky_colour(dir: vec3<f32>) -> vec3<f32> {
    let up = smoothstep(0.0, 0.5, sqrt(max(dir.z, 0.0)));
    return mix(haze_colour(dir), g.sky_zenith.rgb, up);
}

// Distance fog at `p`, worked out per vertex: rgb is the haze to add, a the share of the
// surface's own colour that is kept (it fades fully into the haze at the far distance).
fn fog_at(p: vec3<f32>) -> vec4<f32> {
    let d = distance(g.eye.xyz, p);
    let keep = exp(-g.sun_dir.w * d) * (1.0 - smoothstep(g.pixel.z, g.pixel.w, d));
    let fog = vec4<f32>(haze_colour((p - g.eye.xyz) / max(d, 1e-3)) * (1.0 - keep), keep);
    return select(fog, vec4<f32>(0.0, 0.0, 0.0, 1.0), is_ortho());
}

fn fogged(c: vec3<f32>, fog: vec4<f32>) -> vec3<f32> {
    return c * fog.a + fog.rgb;
}

// Foliage radiance with normal `n` and sunlight `lit`; `clump` in [0, 1] varies the leaf
// density, `height` in [−1, 1] darkens the underside.
fn foliage(slot: f32, tint: f32, lit: f32, n: vec3<f32>, clump: f32, height: f32) -> vec3<f32> {
    let base = g.palette[u32(slot)].rgb * (1.0 + 0.22 * tint);
    // Gaps between leaf clumps are dark; clump tops catch the light.
    let shade = 0.25 + 1.05 * clump * clump;
    let occlusion = 0.4 + 0.6 * clamp(height * 0.5 + 0.5, 0.0, 1.0);
    let wrap = clamp((dot(n, g.sun_dir.xyz) + 0.3) / 1.3, 0.0, 1.0);
    return base * shade * (sky_light(n) * occlusion + g.sun_colour.rgb * wrap * lit * (0.4 + 0.6 * clump));
}

// Exposure, tone mapping (a fitted filmic curve) and display gamma (2); the label goes into
// alpha.
fn encode(c: vec3<f32>, label: f32) -> vec4<f32> {
    let x = max(c, vec3<f32>(0.0)) * g.sun_colour.w;
    let t = x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14);
    return vec4<f32>(sqrt(clamp(t, vec3<f32>(0.0), vec3<f32>(1.0))), label / 255.0);
}

// --- ground (the terrain's, and the top-down map's beyond the terrain) ----------------

// Grain: noise at this many times the base frequency (octaves of 0.6 and 0.3 m in b and a).
const GRAIN_SCALE: f32 = 11.0;

// Distance beyond the shore where the hills read fully as distant forest, m.
const FAR_FOREST_M: f32 = 42.0;

// The ground's colour at `p`, without the finest grain (which views add).
fn albedo(p: vec3<f32>, n: vec3<f32>, bank: f32, beyond: f32, cover: f32) -> vec3<f32> {
    // Octaves of 25, 12, 6 and 3 m (coarse) and of 2.3 and 1.1 m (fine).
    let coarse = noise_at(p.xy, 0.0);
    let fine = noise_at(p.xy * GRAIN_SCALE, 0.0);
    let patches = coarse.b;
    let mottle = fine.r;
    // Forest floor: moss and grass, with leaf litter in patches and under the crowns.
    let moss = g.palette[0].rgb * (0.6 + 0.5 * mottle);
    let litter = g.palette[6].rgb * (1.0 + 0.4 * fine.g);
    var c = mix(moss, litter, clamp(smoothstep(0.5, 0.8, patches) * 0.5 + cover * 0.45, 0.0, 0.85));
    // Undergrowth thickens away from the river; the far hills read as a carpet of crowns.
    let wild = smoothstep(6.0, FAR_FOREST_M, beyond + (patches - 0.5) * 16.0);
    let crowns = coarse.a * 0.6 + mottle * 0.4;
    let trees = mix(g.palette[3].rgb, g.palette[4].rgb, smoothstep(0.3, 0.7, patches));
    let leafy = mix(g.palette[7].rgb, trees, wild);
    c = mix(c, leafy * (0.3 + 0.8 * crowns), wild * 0.9);
    // Bank: mud, gravel or rock with tufts of grass.
    let tufts = smoothstep(0.45, 0.75, fine.g) * 0.6;
    let bank_c = mix(g.palette[1].rgb * 0.75 * (0.8 + 0.4 * mottle), moss, tufts);
    c = mix(c, bank_c, smoothstep(0.25, 0.75, bank + (mottle - 0.5) * 0.5));
    // Steep slopes show bare soil or rock.
    c = mix(c, g.palette[1].rgb * (0.55 + 0.3 * mottle), smoothstep(0.85, 0.55, n.z) * 0.6);
    // Wet and dark at the waterline.
    return c * (1.0 - 0.55 * smoothstep(0.4, 0.0, p.z));
}
