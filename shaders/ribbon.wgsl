// Ribbons: trunks and thin branches as camera-facing strips along their axis, never thinner
// than a pixel, shaded as cylinders.

struct RibbonOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    // −1 to 1 across the strip.
    @location(1) across: f32,
    // Distance along the axis, m.
    @location(2) along: f32,
    @location(3) @interpolate(flat) side: vec3<f32>,
    @location(4) @interpolate(flat) axis: vec3<f32>,
    @location(5) @interpolate(flat) material: f32,
    @location(6) fog: vec4<f32>,
};

const MIN_WIDTH_PX: f32 = 1.0;

struct Strip {
    world: vec3<f32>,
    across: f32,
    along: f32,
    side: vec3<f32>,
    axis: vec3<f32>,
};

fn strip(vi: u32, a: vec4<f32>, b: vec4<f32>) -> Strip {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(0.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(0.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(0.0, 1.0),
    );
    let c = corners[vi];
    let length_m = distance(a.xyz, b.xyz);
    let axis = (b.xyz - a.xyz) / max(length_m, 1e-6);
    let p = mix(a.xyz, b.xyz, c.x);
    var side = cross(axis, to_viewer(p));
    if (length(side) < 1e-4) {
        side = cross(axis, vec3<f32>(1.0, 0.0, 0.0));
    }
    side = normalize(side);
    // Trunks taper to 55 % at the top, branches to 50 % at the tip.
    let taper = select(0.55, 0.5, b.w == 2.0);
    let radius = a.w * mix(1.0, taper, c.x);
    let half_width = max(radius, 0.5 * MIN_WIDTH_PX * pixel_size(p));
    var o: Strip;
    o.world = p + side * (c.y * half_width);
    o.across = c.y;
    o.along = c.x * length_m;
    o.side = side;
    o.axis = axis;
    return o;
}

@vertex
fn vs_ribbon(@builtin(vertex_index) vi: u32, @location(0) a: vec4<f32>, @location(1) b: vec4<f32>) -> RibbonOut {
    let s = strip(vi, a, b);
    var o: RibbonOut;
    o.clip = g.clip_from_world * vec4<f32>(s.world, 1.0);
    o.world = s.world;
    o.across = s.across;
    o.along = s.along;
    o.side = s.side;
    o.axis = s.axis;
    o.material = b.w;
    o.fog = fog_at(s.world);
    return o;
}

@vertex
fn vs_ribbon_shadow(
    @builtin(vertex_index) vi: u32,
    @location(0) a: vec4<f32>,
    @location(1) b: vec4<f32>,
) -> @builtin(position) vec4<f32> {
    return g.clip_from_world * vec4<f32>(strip(vi, a, b).world, 1.0);
}

@fragment
fn fs_ribbon(i: RibbonOut) -> @location(0) vec4<f32> {
    let v = to_viewer(i.world);
    let out = normalize(v - i.axis * dot(v, i.axis) + vec3<f32>(0.0, 0.0, 1e-5));
    let n = normalize(i.side * i.across + out * sqrt(max(1.0 - i.across * i.across, 0.0)));
    let bark = noise_at(vec2<f32>(i.along * 30.0, i.across * 12.0 + i.world.x), 0.0);
    let grain = bark.b;
    var c = g.palette[6].rgb * (0.75 + 0.5 * grain);
    var label = LABEL_VEGETATION;
    if (i.material == 1.0) {
        // Birch: white bark with dark marks.
        let marks = step(0.68, bark.g);
        c = vec3<f32>(0.72, 0.70, 0.66) * (1.0 - 0.8 * marks);
    } else if (i.material == 2.0) {
        c = g.palette[6].rgb * 0.9;
        label = LABEL_BRANCH;
    }
    let radiance = c * (sky_light(n) + sun_light(n, sunlit(i.world, n)));
    return encode(fogged(radiance, i.fog), label);
}
