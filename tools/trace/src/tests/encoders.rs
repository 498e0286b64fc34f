//! Property tests of the `/robots` and `/pucks` encoders against prost, and of the
//! readers on arbitrary bytes.

use super::*;

/// A robot record from arbitrary numbers: positions and headings anywhere (saturating
/// ones included), any colour and behaviour byte, any counts and model values (NaN too).
fn arbitrary_robot(id: u32, f: [f64; 4], b: [u8; 4], n: [u32; 7], m: [f32; 6]) -> RobotRecord {
    RobotRecord {
        x: f[0],
        y: f[1],
        heading: f[2],
        odometry: f[3],
        robot: id,
        color: b[0] % 3,
        behaviour: b[1],
        online: b[2] % 2,
        blocked: b[3] % 2,
        foraged: [n[0], n[1]],
        changes_to: [n[2], n[3]],
        rejected: n[4],
        missed: n[5],
        report: ModelReport {
            shares: [m[0], m[1]],
            scores: [m[2], m[3]],
            thresholds: [m[4], m[5]],
            shots: n[6],
        },
    }
}

proptest::proptest! {
    #[test]
    fn the_direct_robots_encoder_writes_the_bytes_prost_writes(
        tick in proptest::prelude::any::<u64>(),
        rows in proptest::collection::vec(
            (
                proptest::array::uniform4(-3.0e6f64..3.0e6),
                proptest::array::uniform4(proptest::prelude::any::<u8>()),
                proptest::array::uniform7(proptest::prelude::any::<u32>()),
                proptest::array::uniform6(proptest::prelude::any::<f32>()),
            ),
            0..40,
        ),
    ) {
        use prost::Message;
        let robots: Vec<RobotRecord> = rows
            .iter()
            .enumerate()
            .map(|(i, (f, b, n, m))| arbitrary_robot(i as u32 * 7, *f, *b, *n, *m))
            .collect();
        let mut message = crate::proto::Robots::default();
        message.fill(tick, &robots);
        let mut want = Vec::new();
        message.encode_raw(&mut want);
        let mut got = vec![1, 2, 3];
        crate::proto::encode_robots(tick, &robots, &mut got);
        proptest::prop_assert_eq!(got, want);
    }

    #[test]
    fn the_puck_cache_writes_the_bytes_prost_writes_after_every_change(
        sets in proptest::collection::vec(
            (
                proptest::prelude::any::<u64>(),
                proptest::collection::vec(
                    (0u32..5, 0u8..3, -40.0f32..40.0, -40.0f32..40.0),
                    0..8,
                ),
            ),
            1..12,
        ),
    ) {
        use prost::Message;
        // Consecutive sets share most pucks (ids from a small range), as grasps leave them.
        let mut cache = crate::encode::PuckCache::default();
        let bits = |p: &[PuckRecord]| -> Vec<(u32, u8, u32, u32)> {
            p.iter().map(|p| (p.id, p.color, p.x.to_bits(), p.y.to_bits())).collect()
        };
        let mut last: Vec<PuckRecord> = Vec::new();
        for (tick, rows) in &sets {
            let pucks: Vec<PuckRecord> = rows
                .iter()
                .map(|&(id, color, x, y)| PuckRecord { id, color, pad: [0; 3], x, y })
                .collect();
            let changed = cache.update(&pucks);
            proptest::prop_assert_eq!(changed, bits(&pucks) != bits(&last), "changed or not");
            proptest::prop_assert_eq!(cache.records(), &pucks[..]);
            last = pucks.clone();
            let message = crate::proto::Pucks {
                tick: *tick,
                pucks: pucks.iter().map(crate::proto::Puck::from_record).collect(),
            };
            let mut got = vec![9];
            cache.message_into(*tick, &mut got);
            proptest::prop_assert_eq!(got, message.encode_to_vec());
        }
    }

    #[test]
    fn fuzz_robots_messages_never_panic(bytes in proptest::collection::vec(0u8..=255, 0..256)) {
        let _ = RobotsIn::decode(&bytes);
        let _ = PucksIn::decode(&bytes);
        let _ = crate::messages::EventsIn::decode(&bytes);
    }
}
