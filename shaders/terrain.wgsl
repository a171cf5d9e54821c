// Terrain: banks and forest floor. The ground's lit colour (procedural albedo under the sky
// and the sun, with the shadows) is baked once per world into the lightmap
// (`fs_terrain_bake`); views read that and add a fine grain (`fs_terrain`). Beyond the
// planted band undergrowth thickens and the hills are shaded as forest seen from afar.

struct TerrainOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) ground: vec2<f32>,
    @location(1) fog: vec4<f32>,
    @location(2) grain_lod: f32,
};

struct BakeOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) bank: f32,
    @location(3) beyond: f32,
    @location(4) cover: f32,
};

@vertex
fn vs_terrain(@location(0) pos: vec3<f32>, @location(1) normal: vec3<f32>) -> TerrainOut {
    var o: TerrainOut;
    o.clip = g.clip_from_world * vec4<f32>(pos, 1.0);
    o.ground = pos.xy;
    o.fog = fog_at(pos);
    o.grain_lod = noise_lod(pos, normal, GRAIN_SCALE);
    return o;
}

@vertex
fn vs_terrain_bake(
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) bank: f32,
    @location(3) beyond: f32,
    @location(4) cover: f32,
) -> BakeOut {
    var o: BakeOut;
    o.clip = g.clip_from_world * vec4<f32>(pos, 1.0);
    o.world = pos;
    o.normal = normal;
    o.bank = bank;
    o.beyond = beyond;
    o.cover = cover;
    return o;
}

@vertex
fn vs_terrain_shadow(@location(0) pos: vec3<f32>) -> @builtin(position) vec4<f32> {
    return g.clip_from_world * vec4<f32>(pos, 1.0);
}

// Into the lightmap, once per world: the ground's radiance (lit albedo; see `ground_at`), and
// the sunlight on the ground or, over the river, on the water surface. Both the sky's and the
// sun's light on a matte surface are the same from every direction, so nothing here depends
// on the view.
@fragment
fn fs_terrain_bake(i: BakeOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let wet = i.world.z < 0.0;
    let receiver = select(i.world, vec3<f32>(i.world.xy, 0.0), wet);
    let lit = sunlit(receiver, select(n, UP, wet));
    let occlusion = 1.0 - 0.45 * min(i.cover, 1.0);
    let light = sky_light(n) * occlusion + sun_light(n, lit);
    let radiance = albedo(i.world, n, i.bank, i.beyond, i.cover) * light;
    return vec4<f32>(ground_encode(radiance), lit);
}

@fragment
fn fs_terrain(i: TerrainOut) -> @location(0) vec4<f32> {
    var c = ground_at(i.ground).rgb;
    // Past a few mip levels the grain has averaged out: skip the fetch.
    if (i.grain_lod < 5.0) {
        let grain = noise_at(i.ground * GRAIN_SCALE, i.grain_lod);
        c = c * (0.7 + 0.3 * grain.b + 0.3 * grain.a);
    }
    return encode(fogged(c, i.fog), LABEL_GROUND);
}
