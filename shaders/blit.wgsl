// Copies a texture onto the render target, scaled to fit by nearest texel: the demo's image
// (8-bit sRGB values, already tone-mapped on the host) to its composite target, and the
// composite to the window. When the target encodes sRGB itself, the values are decoded first
// so that the bytes on screen are the bytes of the image.

// `Blit` is declared from Rust (`gpu::display::BlitParams`, see gpu::layout).

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var<uniform> blit: Blit;

@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle that covers the target.
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}

fn to_linear(c: f32) -> f32 {
    return select(pow((c + 0.055) / 1.055, 2.4), c / 12.92, c <= 0.04045);
}

@fragment
fn fs(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(src));
    let t = min(vec2<i32>(floor(pos.xy * blit.scale)), size - vec2<i32>(1));
    let c = textureLoad(src, t, 0);
    if (blit.decode == 1u) {
        return vec4<f32>(to_linear(c.r), to_linear(c.g), to_linear(c.b), 1.0);
    }
    return vec4<f32>(c.rgb, 1.0);
}
