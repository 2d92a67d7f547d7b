// The tree's records as pairs of vec4 loads (the same 32 bytes as `Node`, `PrimAabb` and
// `TriAccel`): two 16-byte loads per record instead of eight scalar ones, as llvmpipe gathers
// per component. Prepended to the kernels that traverse a tree (tni.wgsl, plain.wgsl), after
// common_ray.wgsl; each declares `nodes`, `prims` and `tris` as `array<vec4<f32>>`.

fn load_node(i: u32) -> Node {
    let a = nodes_ld(2u * i);
    let b = nodes_ld(2u * i + 1u);
    return Node(a.x, a.y, a.z, a.w, b.x, b.y, bitcast<u32>(b.z), bitcast<u32>(b.w));
}

fn load_prim(i: u32) -> PrimAabb {
    let a = prims_ld(2u * i);
    let b = prims_ld(2u * i + 1u);
    return PrimAabb(a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w);
}

fn load_tri(i: u32) -> TriAccel {
    let a = tris_ld(2u * i);
    let b = tris_ld(2u * i + 1u);
    return TriAccel(a.x, a.y, a.z, a.w, b.x, b.y, b.z, bitcast<u32>(b.w));
}
