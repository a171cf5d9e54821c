// Sky: one triangle at the far depth over the image down to where the ground is always drawn
// (`View::sky_floor`), drawn last where nothing else was; sun, glow and a thin layer of clouds.

struct SkyOut {
    @builtin(position) clip: vec4<f32>,
    // The view ray through the pixel (unnormalised; affine in screen space).
    @location(0) ray: vec3<f32>,
    // The ground point under the pixel, seen from above (affine there too).
    @location(1) below: vec2<f32>,
};

@vertex
fn vs_sky(@builtin(vertex_index) vi: u32) -> SkyOut {
    // (-1, bottom), (3, bottom), (-1, 2 - bottom): its long side passes through the top right.
    let bottom = g.sky_horizon.w;
    let corner = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u));
    let xy = vec2<f32>(corner.x * 2.0 - 1.0, bottom + corner.y * (1.0 - bottom));
    var o: SkyOut;
    o.clip = vec4<f32>(xy, 0.0, 1.0);
    // A point on the pixel's ray one unit in front of the near plane, minus the eye.
    let p = g.world_from_clip * vec4<f32>(xy, 1.0, 1.0);
    o.ray = p.xyz - g.eye.xyz * p.w;
    o.below = p.xy / p.w;
    return o;
}

@fragment
fn fs_sky(i: SkyOut) -> @location(0) vec4<f32> {
    // Seen from above, whatever the terrain does not cover reads as the far forest that
    // surrounds it, lit by the sky and the sun.
    if (is_ortho()) {
        let light = sky_light(UP) + sun_light(UP, 1.0);
        return encode(albedo(vec3<f32>(i.below, 1.0), UP, 0.0, 2.0 * FAR_FOREST_M, 0.0) * light, LABEL_GROUND);
    }
    let dir = normalize(i.ray);
    // Clouds on a plane overhead.
    let plane = dir.xy / (abs(dir.z) + 0.08);
    let clouds = noise_at(plane * 40.0, 1.0);
    let cover = smoothstep(0.5, 0.85, clouds.r * 0.65 + clouds.b * 0.35) * smoothstep(0.0, 0.2, dir.z);
    let cloud = g.sky_horizon.rgb * 1.05 + g.sun_colour.rgb * 0.12;
    let s = max(dot(dir, g.sun_dir.xyz), 0.0);
    let sun = g.sun_colour.rgb * (12.0 * smoothstep(0.99955, 0.99975, s) + 0.5 * exp2(130.0 * (s - 1.0)));
    let c = mix(sky_colour(dir), cloud, cover * 0.6) + sun * step(0.0, dir.z);
    return encode(c, LABEL_SKY);
}
