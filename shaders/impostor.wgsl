// Impostors: far trees and bushes as camera-facing triangles. Fragments cut out a lumpy ellipse
// (or tiered cones for conifers), shaded as if round, and the trunk below it.

struct ImpostorOut {
    @builtin(position) clip: vec4<f32>,
    // Offset from the canopy centre in the impostor's plane, m.
    @location(0) offset: vec2<f32>,
    @location(1) @interpolate(flat) right: vec3<f32>,
    @location(2) @interpolate(flat) facing: vec3<f32>,
    // Palette slot, tint, seed, how far the trunk reaches below the centre (m).
    @location(3) @interpolate(flat) material: vec4<f32>,
    // Canopy radii (m), trunk half width (m), trunk material.
    @location(4) @interpolate(flat) size: vec4<f32>,
    @location(5) fog: vec4<f32>,
    @location(6) @interpolate(flat) leaf_lod: f32,
};

// The crown's outline lies within this radius, in units of its radii.
const CROWN_R: f32 = 1.02;
// The trunk reaches at least this far below the centre, in units of the vertical radius.
const TRUNK_MIN: f32 = 1.1;

// Corner `vi` of the one triangle that holds an impostor, in units of the crown's radii: the
// crown (radius CROWN_R) and the trunk below it (half width `tw`, down to `-t`). One triangle
// instead of a quad: lavapipe shades each 4×4 block once per triangle touching it, and most
// impostors are a few blocks wide. Round crowns sit in a triangle pointing down, its sides
// tangent to the crown; conifers in one pointing up, through the corners of their tiers.
fn outline(vi: u32, conifer: bool, t: f32, tw: f32) -> vec2<f32> {
    let r = CROWN_R;
    let apex = max(2.0 * r, t + max(r, 2.0 * tw));
    let down = max(r * sqrt((apex + r) / (apex - r)), tw * (apex + r) / (apex - t));
    let h = r + t;
    let tiers = max(max(h / (r + 1.0), 0.78 * h / (r + 0.42)), 0.52 * h / (r - 0.12));
    let up = max(tiers * 1.02, tw);
    var corners = array<vec2<f32>, 3>(
        vec2<f32>(-down, r), vec2<f32>(0.0, -apex), vec2<f32>(down, r),
    );
    if (conifer) {
        corners = array<vec2<f32>, 3>(
            vec2<f32>(-up, -t), vec2<f32>(up, -t), vec2<f32>(0.0, r),
        );
    }
    return corners[vi];
}

@vertex
fn vs_impostor(
    @builtin(vertex_index) vi: u32,
    @location(0) a: vec4<f32>,
    @location(1) b: vec4<f32>,
    @location(2) trunk: vec4<f32>,
) -> ImpostorOut {
    let v = to_viewer(a.xyz);
    let facing = normalize(vec3<f32>(v.xy, 0.0) + vec3<f32>(0.0, 0.0, 1e-4));
    let right = normalize(cross(UP, facing));
    let px = pixel_size(a.xyz);
    let trunk_half = max(trunk.y, 0.5 * px);
    let bottom = max(trunk.x, b.x * TRUNK_MIN);
    let slot = floor(b.w);
    let corner = outline(vi, slot == 4.0, bottom / b.x, trunk_half / a.w);
    let offset = corner * vec2<f32>(a.w, b.x);
    // Pulled towards the viewer so it hides its own trunk like the round canopy would.
    let world = a.xyz + right * offset.x + UP * offset.y + facing * (a.w * 0.5);
    var o: ImpostorOut;
    o.clip = g.clip_from_world * vec4<f32>(world, 1.0);
    o.offset = offset;
    o.right = right;
    o.facing = facing;
    o.material = vec4<f32>(slot, (fract(b.w) - 0.5) / 0.45, b.z, bottom);
    o.size = vec4<f32>(a.w, b.x, trunk_half, trunk.z);
    o.fog = fog_at(world);
    // Noise at 60 per unit of the canopy's radius.
    o.leaf_lod = clamp(log2(px * 60.0 * NOISE_TEXELS / NOISE_TILE_M / a.w), 0.0, 8.0);
    return o;
}

@fragment
fn fs_impostor(i: ImpostorOut) -> @location(0) vec4<f32> {
    let u = i.offset / i.size.xy;
    let seed = i.material.z;
    var inside = false;
    var normal_xy = u;
    if (i.material.x == 4.0) {
        // Conifer: three stacked cones, as the near mesh.
        let y = u.y;
        let w = max(
            max(clamp((0.05 - y) / 1.05, 0.0, 1.0) * step(-1.0, y),
                clamp((0.55 - y) / 0.97, 0.0, 1.0) * 0.78 * step(-0.42, y)),
            clamp((1.0 - y) / 0.88, 0.0, 1.0) * 0.52 * step(0.12, y),
        );
        inside = abs(u.x) <= w;
        normal_xy = vec2<f32>(u.x / max(w, 0.05), 0.35);
    } else {
        let edge = 0.93 + 0.07 * sin(u.x * 7.0 + seed) * cos(u.y * 5.0 + seed * 1.3);
        inside = length(u) <= edge;
        normal_xy = u / edge;
    }
    var c: vec3<f32>;
    if (inside) {
        let nz = sqrt(max(1.0 - dot(normal_xy, normal_xy), 0.05));
        let n = normalize(i.right * normal_xy.x + UP * normal_xy.y + i.facing * nz);
        let leaves = noise_at(u * 60.0 + vec2<f32>(seed * 9.0), i.leaf_lod);
        let clump = clamp(leaves.g * 0.65 + leaves.a * 0.45 - 0.05, 0.0, 1.0);
        // Far away: no shadow lookup (the wrapped light still shades the side away from the sun).
        c = foliage(i.material.x, i.material.y, 1.0, n, clump, u.y);
    } else if (i.offset.y < 0.0 && i.offset.y >= -i.material.w && abs(i.offset.x) <= i.size.z) {
        let bark = select(g.palette[6].rgb, vec3<f32>(0.72, 0.70, 0.66), i.size.w > 0.5);
        let n = normalize(i.facing + i.right * (i.offset.x / i.size.z) * 0.8);
        c = bark * (sky_light(n) + sun_light(n, 1.0));
    } else {
        discard;
    }
    return encode(fogged(c, i.fog), LABEL_VEGETATION);
}
