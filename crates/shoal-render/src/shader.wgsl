// shoal-render: one uniform block, five pipelines (seabed, hulls and spheres, lines, shells, overlay).

struct Globals {
    view_proj: mat4x4<f32>,
    // xyz: the eye, relative to the scene origin.
    eye: vec4<f32>,
    // xyz: unit vector towards the light; w: ambient share.
    light: vec4<f32>,
    // rgb: water colour (the fog and the background); a: fog density, 1/m.
    water: vec4<f32>,
    // rgb: seabed colour (from its depth); a: grid spacing, m.
    floor: vec4<f32>,
    // x, y: frame width and height in pixels.
    screen: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var atlas: texture_2d<f32>;
@group(0) @binding(2) var atlas_sampler: sampler;

fn fogged(c: vec3<f32>, world: vec3<f32>) -> vec3<f32> {
    let d = distance(world, g.eye.xyz);
    return mix(g.water.rgb, c, exp(-g.water.a * d));
}

// ---- hulls, collision spheres (opaque) and reaction shells (translucent) ----

struct MeshIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // 1: the instance's colour; 0: white (the heading mark).
    @location(2) tint: f32,
    @location(3) m0: vec4<f32>,
    @location(4) m1: vec4<f32>,
    @location(5) m2: vec4<f32>,
    @location(6) m3: vec4<f32>,
    @location(7) colour: vec4<f32>,
};

struct MeshOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec4<f32>,
};

@vertex
fn vs_mesh(v: MeshIn) -> MeshOut {
    let m = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let w = m * vec4<f32>(v.pos, 1.0);
    var o: MeshOut;
    o.clip = g.view_proj * w;
    o.world = w.xyz;
    o.normal = (m * vec4<f32>(v.normal, 0.0)).xyz;
    o.colour = vec4<f32>(mix(vec3<f32>(0.97, 0.97, 0.95), v.colour.rgb, v.tint), v.colour.a);
    return o;
}

fn lit(c: vec3<f32>, n: vec3<f32>, world: vec3<f32>) -> vec3<f32> {
    let l = g.light.xyz;
    let diffuse = max(dot(n, l), 0.0);
    let v = normalize(g.eye.xyz - world);
    let h = normalize(l + v);
    let spec = pow(max(dot(n, h), 0.0), 40.0) * 0.3;
    return c * (g.light.w + (1.0 - g.light.w) * diffuse) + vec3<f32>(spec);
}

@fragment
fn fs_mesh(i: MeshOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    return vec4<f32>(fogged(lit(i.colour.rgb, n, i.world), i.world), 1.0);
}

@fragment
fn fs_shell(i: MeshOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let v = normalize(g.eye.xyz - i.world);
    // Denser towards the silhouette, so the shell reads as a sphere and not as a haze.
    let rim = 1.0 - abs(dot(n, v));
    let a = i.colour.a * (0.35 + 0.65 * rim * rim);
    return vec4<f32>(fogged(lit(i.colour.rgb, n, i.world), i.world), a);
}

// ---- seabed ----

struct FloorOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn vs_floor(@location(0) pos: vec3<f32>) -> FloorOut {
    var o: FloorOut;
    o.clip = g.view_proj * vec4<f32>(pos, 1.0);
    o.world = pos;
    return o;
}

fn grid_line(p: vec2<f32>) -> f32 {
    let d = abs(fract(p - 0.5) - 0.5) / max(fwidth(p), vec2<f32>(1e-6));
    return 1.0 - min(min(d.x, d.y), 1.0);
}

@fragment
fn fs_floor(i: FloorOut) -> @location(0) vec4<f32> {
    let p = i.world.xy / g.floor.a;
    let minor = grid_line(p);
    let major = grid_line(p / 5.0);
    let base = g.floor.rgb * 0.55;
    let c = mix(base, base * 1.6 + vec3<f32>(0.04), max(0.35 * minor, 0.8 * major));
    return vec4<f32>(fogged(c, i.world), 1.0);
}

// ---- trails, formation targets, depth drop lines ----

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) colour: vec4<f32>,
};

@vertex
fn vs_line(@location(0) pos: vec3<f32>, @location(1) colour: vec4<f32>) -> LineOut {
    var o: LineOut;
    o.clip = g.view_proj * vec4<f32>(pos, 1.0);
    o.world = pos;
    o.colour = colour;
    return o;
}

@fragment
fn fs_line(i: LineOut) -> @location(0) vec4<f32> {
    return vec4<f32>(fogged(i.colour.rgb, i.world), i.colour.a);
}

// ---- overlay: the legend (pixel coordinates, glyphs from the atlas) ----

struct TextOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) colour: vec4<f32>,
};

@vertex
fn vs_text(@location(0) px: vec2<f32>, @location(1) uv: vec2<f32>, @location(2) colour: vec4<f32>) -> TextOut {
    var o: TextOut;
    o.clip = vec4<f32>(px.x / g.screen.x * 2.0 - 1.0, 1.0 - px.y / g.screen.y * 2.0, 0.0, 1.0);
    o.uv = uv;
    o.colour = colour;
    return o;
}

@fragment
fn fs_text(i: TextOut) -> @location(0) vec4<f32> {
    let cover = textureSample(atlas, atlas_sampler, i.uv).r;
    return vec4<f32>(i.colour.rgb, i.colour.a * cover);
}
