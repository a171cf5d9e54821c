// Canopies and bushes: unit meshes (lumpy spheres, tiered cones) scaled, turned and lumped
// per instance; foliage shaded with leaf clumps, self-shadowing and wrapped light.

struct CanopyOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // The unrotated offset from the centre, m, and (w) the unit height in the canopy.
    @location(2) local: vec4<f32>,
    // Palette slot, tint, seed.
    @location(3) @interpolate(flat) material: vec3<f32>,
    @location(4) fog: vec4<f32>,
    @location(5) leaf_lod: f32,
};

// Leaf clumps: noise at this many times the base frequency (octaves of 0.5 and 0.12 m in g, a).
const LEAF_SCALE: f32 = 48.0;

struct Placed {
    world: vec3<f32>,
    normal: vec3<f32>,
    local: vec3<f32>,
};

// Radial lumps of a canopy, a function of the unit position only (so shared vertices agree).
fn lump(u: vec3<f32>, seed: f32) -> f32 {
    return 0.11 * sin(dot(u, vec3<f32>(4.1, 2.3, 3.7)) + seed)
        + 0.08 * sin(dot(u, vec3<f32>(-2.9, 5.3, 1.9)) + seed * 1.7)
        + 0.05 * sin(dot(u, vec3<f32>(6.7, -4.1, -5.3)) + seed * 2.3);
}

fn place(unit: vec3<f32>, normal: vec3<f32>, a: vec4<f32>, b: vec4<f32>) -> Placed {
    let conifer = floor(b.w) == 4.0;
    let bump = lump(unit, b.z) * select(1.0, 0.35, conifer);
    let scale = vec3<f32>(a.w, a.w, b.x);
    let cs = vec2<f32>(cos(b.y), sin(b.y));
    let turn = mat3x3<f32>(vec3<f32>(cs.x, cs.y, 0.0), vec3<f32>(-cs.y, cs.x, 0.0), UP);
    var o: Placed;
    o.local = unit * scale * (1.0 + bump);
    o.world = a.xyz + turn * o.local;
    o.normal = normalize(turn * (normal / scale));
    return o;
}

@vertex
fn vs_canopy(
    @location(0) unit: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) a: vec4<f32>,
    @location(3) b: vec4<f32>,
) -> CanopyOut {
    let q = place(unit, normal, a, b);
    var o: CanopyOut;
    o.clip = g.clip_from_world * vec4<f32>(q.world, 1.0);
    o.world = q.world;
    o.normal = q.normal;
    o.local = vec4<f32>(q.local, unit.z);
    o.material = vec3<f32>(floor(b.w), (fract(b.w) - 0.5) / 0.45, b.z);
    o.fog = fog_at(q.world);
    o.leaf_lod = noise_lod(q.world, q.normal, LEAF_SCALE);
    return o;
}

@vertex
fn vs_canopy_shadow(
    @location(0) unit: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) a: vec4<f32>,
    @location(3) b: vec4<f32>,
) -> @builtin(position) vec4<f32> {
    return g.clip_from_world * vec4<f32>(place(unit, normal, a, b).world, 1.0);
}

@fragment
fn fs_canopy(i: CanopyOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    // Leaf clumps, projected from the side.
    let q = i.local.xyz;
    let uv = vec2<f32>(q.x + 0.6 * q.y, q.z + 0.4 * q.y) * LEAF_SCALE + vec2<f32>(i.material.z * 9.0);
    let leaves = noise_at(uv, i.leaf_lod);
    let clump = clamp(leaves.g * 0.65 + leaves.a * 0.45 - 0.05, 0.0, 1.0);
    let c = foliage(i.material.x, i.material.y, sunlit(i.world, n), n, clump, i.local.w);
    return encode(fogged(c, i.fog), LABEL_VEGETATION);
}
