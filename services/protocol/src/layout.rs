//! `layout`: how the robots are split over agent processes. Block `k` of `agents` holds a
//! contiguous range of robot ids; the world and every agent compute it the same way.

use std::ops::Range;

/// The robot ids of block `k` when `robots` robots are split into `agents` blocks.
pub fn block(robots: u32, agents: u32, k: u32) -> Range<u32> {
    debug_assert!(agents >= 1 && k < agents && agents <= robots);
    let start = (k as u64 * robots as u64 / agents as u64) as u32;
    let end = ((k as u64 + 1) * robots as u64 / agents as u64) as u32;
    start..end
}

/// The block that holds exactly the robots `first..=last`, if any.
pub fn block_of_range(robots: u32, agents: u32, first: u32, last: u32) -> Option<u32> {
    (0..agents).find(|&k| {
        let b = block(robots, agents, k);
        b.start == first && b.end == last + 1
    })
}

/// The blocks as human-readable inclusive ranges, e.g. `0-9, 10-19`.
pub fn describe(robots: u32, agents: u32) -> String {
    (0..agents)
        .map(|k| {
            let b = block(robots, agents, k);
            format!("{}-{}", b.start, b.end - 1)
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parses a robot range flag: `7` or `0-9` (inclusive).
pub fn parse_range(s: &str) -> Result<(u32, u32), String> {
    let parse = |t: &str| {
        t.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{s}' is not a robot range like 0-9"))
    };
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (parse(a)?, parse(b)?),
        None => {
            let a = parse(s)?;
            (a, a)
        }
    };
    if a > b {
        return Err(format!("robot range '{s}' runs backwards"));
    }
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_every_robot_once() {
        for robots in 1..40 {
            for agents in 1..=robots {
                let mut next = 0;
                for k in 0..agents {
                    let b = block(robots, agents, k);
                    assert_eq!(b.start, next);
                    assert!(!b.is_empty());
                    next = b.end;
                }
                assert_eq!(next, robots);
            }
        }
    }

    #[test]
    fn range_maps_to_its_block() {
        assert_eq!(block_of_range(20, 2, 0, 9), Some(0));
        assert_eq!(block_of_range(20, 2, 10, 19), Some(1));
        assert_eq!(block_of_range(20, 2, 0, 4), None);
        assert_eq!(describe(20, 4), "0-4, 5-9, 10-14, 15-19");
    }

    #[test]
    fn parses_ranges() {
        assert_eq!(parse_range("0-9"), Ok((0, 9)));
        assert_eq!(parse_range("7"), Ok((7, 7)));
        assert!(parse_range("9-0").is_err());
        assert!(parse_range("a-b").is_err());
    }
}
