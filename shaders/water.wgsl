// Water: a flat surface at z = 0 with ripples, fresnel reflection of the sky and of the tree
// lines on the banks, sun glint, shallows near the banks, and tree shadows (from the
// lightmap, baked at the water surface).

struct WaterOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) lateral: f32,
    @location(2) half_width: f32,
    @location(3) left: vec2<f32>,
    @location(4) fog: vec4<f32>,
    @location(5) ripple_lod: f32,
};

// Ripples: noise at this many times the base frequency (octaves of 2.8, 1.4, 0.7, 0.35 m).
const RIPPLE_SCALE: f32 = 9.0;
// Height of the tree line above the water, m.
const TREE_LINE_M: f32 = 9.0;

@vertex
fn vs_water(
    @location(0) xy: vec2<f32>,
    @location(1) lateral: f32,
    @location(2) half_width: f32,
    @location(3) left: vec2<f32>,
) -> WaterOut {
    var o: WaterOut;
    let p = vec3<f32>(xy, 0.0);
    o.clip = g.clip_from_world * vec4<f32>(p, 1.0);
    o.world = p;
    o.lateral = lateral;
    o.half_width = half_width;
    o.left = left;
    o.fog = fog_at(p);
    o.ripple_lod = noise_lod(p, UP, RIPPLE_SCALE);
    return o;
}

@fragment
fn fs_water(i: WaterOut) -> @location(0) vec4<f32> {
    let p = i.world;
    let v = to_viewer(p);
    // Ripple slopes from the noise octaves; coarser mip levels calm them with distance.
    // Past a few mip levels the ripples have averaged out: skip the fetch.
    var waves = vec4<f32>(0.5);
    if (i.ripple_lod < 6.0) {
        waves = noise_at(p.xy * RIPPLE_SCALE, i.ripple_lod);
    }
    let slope = (waves.gb - 0.5) * 0.18 + (waves.a - 0.5) * vec2<f32>(0.08, -0.08);
    let n = normalize(vec3<f32>(slope, 1.0));
    let r = reflect(-v, n);
    let f = 1.0 - max(dot(n, v), 0.0);
    let f2 = f * f;
    let fresnel = 0.02 + 0.98 * f2 * f2 * f;

    // What the reflected ray meets: the sky, or the trees on the bank it crosses towards.
    var reflected = sky_colour(r);
    let rh = length(r.xy);
    // (Seen from above there is no tree line to reflect.)
    if (rh > 1e-4) {
        let across = dot(r.xy / rh, i.left);
        let room = select(i.half_width + i.lateral, i.half_width - i.lateral, across > 0.0);
        let to_bank = min(max(room, 0.0) / max(abs(across), 1e-3), 400.0);
        let line = TREE_LINE_M * (0.75 + 0.5 * waves.r);
        let trees = smoothstep(1.15, 0.85, r.z / rh * to_bank / line);
        let foliage = mix(g.palette[3].rgb, g.palette[4].rgb, 0.4)
            * (g.ambient.rgb * 0.8 + g.sun_colour.rgb * 0.3 * max(g.sun_dir.z, 0.0));
        reflected = mix(reflected, foliage, select(trees, 0.0, is_ortho()));
    }

    let lit = ground_at(p.xy).a;
    let diffuse = g.ambient.rgb + g.sun_colour.rgb * max(g.sun_dir.z, 0.0) * lit;
    var body = g.palette[2].rgb * diffuse;
    // Shallows show the bed near the banks.
    let shore = i.half_width - abs(i.lateral);
    body = mix(body, g.palette[1].rgb * 0.6 * diffuse, smoothstep(1.8, 0.0, shore) * 0.7);
    var c = mix(body, reflected * (0.8 + 0.2 * lit), fresnel);
    // Sun glint (about the 220th power of the cosine).
    c = c + g.sun_colour.rgb * 3.0 * lit * exp2(317.0 * (min(dot(r, g.sun_dir.xyz), 1.0) - 1.0));
    return encode(fogged(c, i.fog), LABEL_WATER);
}
