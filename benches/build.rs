//! `cargo bench --bench build`: binned-SAH build throughput (Mtris/s) at 1:1 and 5:1 for each
//! built-in scene, on one thread and on all threads. Frames are the scenes' middle frames.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use hart::bvh::{build, BuildParams};

fn bench(c: &mut Criterion) {
    let scenes: Vec<String> = match std::env::var("HART_BENCH_SCENES") {
        Ok(s) => s.split(',').map(String::from).collect(),
        Err(_) => hart::scene::spec::builtin_names().map(String::from).collect(),
    };
    for name in scenes {
        let s = hart::scene::spec::load(&name).expect("scene");
        let tris = s.triangles_at(0.5 * s.duration_s);
        let mut g = c.benchmark_group(format!("build/{name}"));
        g.throughput(Throughput::Elements(tris.len() as u64));
        g.sample_size(if tris.len() > 1_000_000 { 10 } else { 20 });
        for kt in [1.0f32, 5.0] {
            for parallel in [false, true] {
                let mut p = BuildParams::ratio(kt);
                p.parallel = parallel;
                let id = format!("{kt}:1/{}", if parallel { "all-threads" } else { "1-thread" });
                g.bench_with_input(BenchmarkId::from_parameter(id), &p, |b, p| b.iter(|| build(&tris, p)));
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
