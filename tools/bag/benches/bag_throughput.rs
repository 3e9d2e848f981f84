//! Offline write and read throughput for 100-byte messages (10 topics, 1 kHz spacing), with
//! the default options (zstd chunks of 100 KiB, 100 ms duration flushes). Reference: MCAP
//! storage alone ~0.39 M msg/s (rosbag2 issue 1787).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tendon_bag::{Bag, BagWriter, MapSource, MessageFilter, TopicInfo, WriterOptions};

const N: u64 = 100_000;

fn payload(i: u64) -> Vec<u8> {
    // std_msgs/String CDR of exactly 100 bytes with varying content.
    let mut v = vec![0, 1, 0, 0];
    v.extend_from_slice(&92u32.to_le_bytes());
    v.extend((0..91).map(|k| b'a' + ((i + k) % 26) as u8));
    v.push(0);
    v
}

fn write_bag(dir: &std::path::Path, payloads: &[Vec<u8>]) {
    let defs = MapSource::new().with("std_msgs/msg/String", "string data\n");
    let mut w = BagWriter::create(dir, WriterOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let chans: Vec<_> = (0..10)
        .map(|i| w.add_topic(&TopicInfo::new(&format!("/t{i}"), "std_msgs/msg/String"), &defs).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    for i in 0..N {
        let t = 1_000_000_000 + (i / 10) * 1_000_000 + i % 10;
        w.write(chans[(i % 10) as usize], t, t, &payloads[(i % 64) as usize], i as u32).unwrap_or_else(|e| panic!("{e}"));
    }
    w.finish().unwrap_or_else(|e| panic!("{e}"));
}

fn bench(c: &mut Criterion) {
    let payloads: Vec<Vec<u8>> = (0..64).map(payload).collect();
    let root = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let mut g = c.benchmark_group("bag_100B");
    g.throughput(Throughput::Elements(N));
    g.sample_size(10);
    let mut k = 0;
    g.bench_function("write", |b| {
        b.iter(|| {
            k += 1;
            write_bag(&root.path().join(format!("w{k}")), &payloads);
        })
    });
    let read_dir = root.path().join("r");
    write_bag(&read_dir, &payloads);
    let bag = Bag::open(&read_dir).unwrap_or_else(|e| panic!("{e}"));
    g.bench_function("read", |b| {
        b.iter(|| {
            let n = bag.messages(&MessageFilter::default()).unwrap_or_else(|e| panic!("{e}")).filter(|m| m.is_ok()).count();
            assert_eq!(n as u64, N);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
