//! Frame lists as farm tools write them, and their split into shards.
//!
//! A list is a comma-separated set of items: `N` (one frame), `A-B` (A to B, both
//! included, as Deadline, Royal Render and Blender's command line write it), `A..B`
//! (half-open, as in Rust), `A..=B` (B included), and any range with a step, `A..B:S`,
//! `A-B:S` or `A..=B:S` (every S-th frame from A). The frames are rendered in ascending
//! order, each once however often it is named.
//!
//! One range (the common case, and the only one that may be huge) is kept as a
//! progression and never expanded; a list of several items is expanded into its sorted
//! frames, at most [`MAX_LISTED`] of them.
//!
//! A [`Shard`] takes every N-th frame of a list (interleaved: frame `i` of the list goes
//! to shard `i mod N`), or one of N contiguous chunks, so that N processes render every
//! frame exactly once between them.

use std::ops::Range;

/// Most frames a list of several items may name (a single range has no limit).
pub const MAX_LISTED: u64 = 10_000_000;

/// An ascending list of distinct frames.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FrameList {
    /// `first + k * step` for `k` in `0..count`.
    Steps {
        /// The first frame.
        first: u32,
        /// The distance between frames (at least 1).
        step: u64,
        /// How many frames (at least 1).
        count: u64,
    },
    /// These frames, ascending and distinct (at least one).
    Listed(Vec<u32>),
}

impl FrameList {
    /// The frames of a half-open range (which must not be empty).
    pub fn range(r: Range<u32>) -> FrameList {
        FrameList::Steps {
            first: r.start,
            step: 1,
            count: u64::from(r.end.saturating_sub(r.start)).max(1),
        }
    }

    /// One frame.
    pub fn single(frame: u32) -> FrameList {
        FrameList::Steps {
            first: frame,
            step: 1,
            count: 1,
        }
    }

    /// Parses a list (see the module docs); errors say which item is wrong and why.
    pub fn parse(text: &str) -> Result<FrameList, String> {
        let items: Vec<&str> = text.split(',').map(str::trim).collect();
        let mut lists = Vec::with_capacity(items.len());
        for item in &items {
            if item.is_empty() {
                return Err(format!(
                    "`{text}`: an empty item (two commas, or one at an end)"
                ));
            }
            lists.push(parse_item(item).map_err(|e| format!("`{item}`: {e}"))?);
        }
        if lists.len() == 1 {
            return Ok(lists.remove(0));
        }
        let total: u64 = lists.iter().map(FrameList::len).sum();
        if total > MAX_LISTED {
            return Err(format!(
                "`{text}` names {total} frames in several items; at most {MAX_LISTED} may be listed (one range may be any length)"
            ));
        }
        let mut frames: Vec<u32> = lists.iter().flat_map(FrameList::iter).collect();
        frames.sort_unstable();
        frames.dedup();
        Ok(FrameList::Listed(frames))
    }

    /// How many frames.
    pub fn len(&self) -> u64 {
        match self {
            FrameList::Steps { count, .. } => *count,
            FrameList::Listed(v) => v.len() as u64,
        }
    }

    /// Never true: a list has at least one frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `i` of the list (`i < len`).
    pub fn get(&self, i: u64) -> u32 {
        match self {
            FrameList::Steps { first, step, .. } => (u64::from(*first) + i * step) as u32,
            FrameList::Listed(v) => v[i as usize],
        }
    }

    /// The first frame.
    pub fn first(&self) -> u32 {
        self.get(0)
    }

    /// The last frame.
    pub fn last(&self) -> u32 {
        self.get(self.len() - 1)
    }

    /// The frames in order.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }

    /// The smallest half-open range holding every frame (`last + 1` saturates at
    /// `u32::MAX`, which no frame reaches: see `parse_item`).
    pub fn bounds(&self) -> Range<u32> {
        self.first()..self.last().saturating_add(1)
    }

    /// Whether the list is every frame of `bounds()`.
    pub fn is_contiguous(&self) -> bool {
        u64::from(self.last() - self.first()) + 1 == self.len()
    }

    /// The frames of shard `shard.index` of `shard.count`: `None` if that shard has no
    /// frames (more shards than frames).
    pub fn shard(&self, shard: Shard) -> Option<FrameList> {
        let (n, count) = (self.len(), u64::from(shard.count));
        let i = u64::from(shard.index);
        let (start, stride, len) = match shard.mode {
            ShardMode::Interleave => (i, count, n.saturating_sub(i).div_ceil(count)),
            ShardMode::Chunk => {
                // The first `n % count` chunks take one frame more.
                let (base, extra) = (n / count, n % count);
                let start = i * base + i.min(extra);
                (start, 1, base + u64::from(i < extra))
            }
        };
        if len == 0 {
            return None;
        }
        Some(match self {
            FrameList::Steps { step, .. } => FrameList::Steps {
                first: self.get(start),
                step: step * stride,
                count: len,
            },
            FrameList::Listed(v) => {
                FrameList::Listed((0..len).map(|k| v[(start + k * stride) as usize]).collect())
            }
        })
    }
}

impl std::fmt::Display for FrameList {
    /// The list in the syntax [`FrameList::parse`] reads.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameList::Steps {
                first, count: 1, ..
            } => write!(f, "{first}"),
            FrameList::Steps { first, step: 1, .. } => write!(f, "{first}..={}", self.last()),
            FrameList::Steps { first, step, .. } => write!(f, "{first}..={}:{step}", self.last()),
            FrameList::Listed(v) => {
                let text: Vec<String> = v.iter().map(u32::to_string).collect();
                write!(f, "{}", text.join(","))
            }
        }
    }
}

/// A frame number: at most `u32::MAX - 1` (so every frame has a half-open end).
fn number(s: &str) -> Result<u32, String> {
    number_to(s, u32::MAX - 1)
}

fn number_to(s: &str, max: u32) -> Result<u32, String> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("`{s}` is not a frame number"));
    }
    match s.parse::<u64>() {
        Ok(n) if n <= u64::from(max) => Ok(n as u32),
        _ => Err(format!("frame {s} is too large (at most {max})")),
    }
}

/// One item: `N`, `A-B`, `A..B`, `A..=B`, each range optionally with `:S`.
fn parse_item(item: &str) -> Result<FrameList, String> {
    let (range, step) = match item.split_once(':') {
        Some((r, s)) => {
            let step = number(s).map_err(|_| format!("the step `{s}` is not a whole number"))?;
            if step == 0 {
                return Err("a step of 0".into());
            }
            (r, u64::from(step))
        }
        None => (item, 1),
    };
    let (first, end_incl) = if let Some((a, b)) = range.split_once("..=") {
        (number(a)?, number(b)?)
    } else if let Some((a, b)) = range.split_once("..") {
        // The end of a half-open range may be one past the last frame there is.
        let (a, b) = (number(a)?, number_to(b, u32::MAX)?);
        if b <= a {
            return Err(format!(
                "{a}..{b} is empty (`..` leaves out its end; `..=` or `-` includes it)"
            ));
        }
        (a, b - 1)
    } else if let Some((a, b)) = range.split_once('-') {
        (number(a)?, number(b)?)
    } else {
        if step != 1 {
            return Err("a step needs a range (`A..B:S`)".into());
        }
        return Ok(FrameList::single(number(range)?));
    };
    if end_incl < first {
        return Err(format!("it ends ({end_incl}) before it starts ({first})"));
    }
    Ok(FrameList::Steps {
        first,
        step,
        count: u64::from(end_incl - first) / step + 1,
    })
}

/// How a list is split between shards.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShardMode {
    /// Frame `i` of the list to shard `i mod N`: every shard gets early and late frames.
    #[default]
    Interleave,
    /// N contiguous chunks, the first ones a frame longer when N does not divide the
    /// list: each shard's frames are a continuous piece of the sequence.
    Chunk,
}

/// One of N processes rendering a list between them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, from 0.
    pub index: u32,
    /// How many shards.
    pub count: u32,
    /// How the list is split.
    pub mode: ShardMode,
}

impl Shard {
    /// Parses `I/N` (I from 0 to N - 1).
    pub fn parse(text: &str, mode: ShardMode) -> Result<Shard, String> {
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("`{text}`: a shard is written I/N (shard I of N, from 0)"))?;
        let parse = |s: &str| {
            s.parse::<u32>()
                .map_err(|_| format!("`{text}`: `{s}` is not a whole number"))
        };
        Shard::new(parse(i)?, parse(n)?, mode).map_err(|e| format!("`{text}`: {e}"))
    }

    /// Shard `index` of `count`.
    pub fn new(index: u32, count: u32, mode: ShardMode) -> Result<Shard, String> {
        if count == 0 {
            return Err("0 shards".into());
        }
        if index >= count {
            return Err(format!(
                "shard {index} of {count} does not exist (shards count from 0 to {})",
                count - 1
            ));
        }
        Ok(Shard { index, count, mode })
    }

    /// The shard a scheduler's variables name, if any: a Slurm job array task
    /// (`SLURM_ARRAY_TASK_ID` with `SLURM_ARRAY_TASK_COUNT`, or with
    /// `SLURM_ARRAY_TASK_MIN` and `SLURM_ARRAY_TASK_MAX`), or a Kubernetes Indexed Job's
    /// pod (`JOB_COMPLETION_INDEX`, with the count from `count` or `KINESCOPE_SHARDS`).
    /// `var` reads a variable. Partial or conflicting variables are errors, never a
    /// silent render of everything.
    pub fn from_env(
        var: &dyn Fn(&str) -> Option<String>,
        count: Option<u32>,
        mode: ShardMode,
    ) -> Result<Option<Shard>, String> {
        let num = |name: &str| -> Result<Option<u32>, String> {
            match var(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse::<u32>()
                    .map(Some)
                    .map_err(|_| format!("{name}={v} is not a whole number")),
            }
        };
        let slurm = num("SLURM_ARRAY_TASK_ID")?;
        let k8s = num("JOB_COMPLETION_INDEX")?;
        let env_count = num(ENV_SHARDS)?;
        let count = match (count, env_count) {
            (Some(a), Some(b)) if a != b => {
                return Err(format!("--shards {a} and {ENV_SHARDS}={b} disagree"));
            }
            (a, b) => a.or(b),
        };
        match (slurm, k8s) {
            (Some(_), Some(_)) => Err(
                "both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set: say which shard this is with --shard I/N".into(),
            ),
            (Some(id), None) => {
                let task_count = num("SLURM_ARRAY_TASK_COUNT")?;
                let (min, max) = (num("SLURM_ARRAY_TASK_MIN")?, num("SLURM_ARRAY_TASK_MAX")?);
                let (index, n) = match (task_count, min, max) {
                    (_, Some(min), Some(max)) => {
                        if max < min || id < min || id > max {
                            return Err(format!(
                                "SLURM_ARRAY_TASK_ID={id} is outside SLURM_ARRAY_TASK_MIN={min}..SLURM_ARRAY_TASK_MAX={max}"
                            ));
                        }
                        let n = max - min + 1;
                        if task_count.is_some_and(|c| c != n) {
                            return Err(format!(
                                "SLURM_ARRAY_TASK_COUNT={} disagrees with SLURM_ARRAY_TASK_MIN={min}..SLURM_ARRAY_TASK_MAX={max} (an array with gaps or a step: give --shard I/N)",
                                task_count.unwrap_or(0)
                            ));
                        }
                        (id - min, n)
                    }
                    (Some(c), None, None) => (id, c),
                    _ => {
                        return Err(format!(
                            "SLURM_ARRAY_TASK_ID={id} is set without SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_MAX: the shard count is unknown"
                        ));
                    }
                };
                if count.is_some_and(|c| c != n) {
                    return Err(format!(
                        "the Slurm array has {n} tasks but {} shards were asked for",
                        count.unwrap_or(0)
                    ));
                }
                Shard::new(index, n, mode).map(Some).map_err(|e| format!("Slurm array: {e}"))
            }
            (None, Some(index)) => {
                let n = count.ok_or_else(|| {
                    format!(
                        "JOB_COMPLETION_INDEX={index} is set but the shard count is not: give --shards N or set {ENV_SHARDS} (the Job's completions)"
                    )
                })?;
                Shard::new(index, n, mode)
                    .map(Some)
                    .map_err(|e| format!("JOB_COMPLETION_INDEX: {e}"))
            }
            (None, None) => match count {
                Some(n) if n > 1 => Err(format!(
                    "{n} shards, but which one is this? Give --shard I/{n}, or run it as a Slurm array task or a Kubernetes Indexed Job"
                )),
                _ => Ok(None),
            },
        }
    }
}

/// The variable that gives a Kubernetes Indexed Job's shard count.
pub const ENV_SHARDS: &str = "KINESCOPE_SHARDS";

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(s: &str) -> Vec<u32> {
        FrameList::parse(s).unwrap().iter().collect()
    }

    #[test]
    fn every_form_parses() {
        assert_eq!(frames("7"), [7]);
        assert_eq!(frames("1-4"), [1, 2, 3, 4]);
        assert_eq!(frames("1..4"), [1, 2, 3]);
        assert_eq!(frames("1..=4"), [1, 2, 3, 4]);
        assert_eq!(frames("0..20:5"), [0, 5, 10, 15]);
        assert_eq!(frames("0..=20:5"), [0, 5, 10, 15, 20]);
        assert_eq!(frames("0-20:5"), [0, 5, 10, 15, 20]);
        assert_eq!(frames("1,3,5-9"), [1, 3, 5, 6, 7, 8, 9]);
        assert_eq!(frames("9, 1 ,3,1-3"), [1, 2, 3, 9]);
        assert_eq!(frames("0..100:5").len(), 20);
        let huge = FrameList::parse("0..4294967295").unwrap();
        assert_eq!(huge.len(), 4_294_967_295);
        assert_eq!(huge.last(), 4_294_967_294);
        assert_eq!(huge.bounds(), 0..u32::MAX);
        assert_eq!(FrameList::parse("3..=9:3").unwrap().to_string(), "3..=9:3");
        assert_eq!(FrameList::parse("5,1").unwrap().to_string(), "1,5");
    }

    #[test]
    fn malformed_lists_say_what_is_wrong() {
        let err = |s: &str| FrameList::parse(s).unwrap_err();
        assert_eq!(err(""), "``: an empty item (two commas, or one at an end)");
        assert_eq!(
            err("1,,2"),
            "`1,,2`: an empty item (two commas, or one at an end)"
        );
        assert_eq!(err("5-3"), "`5-3`: it ends (3) before it starts (5)");
        assert_eq!(
            err("5..5"),
            "`5..5`: 5..5 is empty (`..` leaves out its end; `..=` or `-` includes it)"
        );
        assert_eq!(err("0..10:0"), "`0..10:0`: a step of 0");
        assert_eq!(
            err("0..10:x"),
            "`0..10:x`: the step `x` is not a whole number"
        );
        assert_eq!(err("4:2"), "`4:2`: a step needs a range (`A..B:S`)");
        assert_eq!(err("a-b"), "`a-b`: `a` is not a frame number");
        assert_eq!(err("-3"), "`-3`: `` is not a frame number");
        assert_eq!(
            err("4294967295"),
            "`4294967295`: frame 4294967295 is too large (at most 4294967294)"
        );
        assert_eq!(
            err("99999999999999999999"),
            "`99999999999999999999`: frame 99999999999999999999 is too large (at most 4294967294)"
        );
        assert_eq!(
            err("0..9000000,9000000..=11000000"),
            "`0..9000000,9000000..=11000000` names 11000001 frames in several items; at most 10000000 may be listed (one range may be any length)"
        );
    }

    #[test]
    fn shards_partition_every_list() {
        for list in ["0..10", "3..=40:3", "1,3,5-9,20", "7", "0..1000"] {
            let all = frames(list);
            for n in [1, 2, 3, 4, 7, 10, 16, 1001] {
                for mode in [ShardMode::Interleave, ShardMode::Chunk] {
                    let list_ = FrameList::parse(list).unwrap();
                    let mut seen: Vec<u32> = (0..n)
                        .filter_map(|i| list_.shard(Shard::new(i, n, mode).unwrap()))
                        .flat_map(|s| s.iter().collect::<Vec<_>>())
                        .collect();
                    seen.sort_unstable();
                    assert_eq!(seen, all, "{list} in {n} {mode:?}");
                    // Shards differ in length by at most one frame.
                    let lens: Vec<u64> = (0..n)
                        .map(|i| {
                            list_
                                .shard(Shard::new(i, n, mode).unwrap())
                                .map_or(0, |s| s.len())
                        })
                        .collect();
                    assert!(
                        lens.iter().max().unwrap() - lens.iter().min().unwrap() <= 1,
                        "{lens:?}"
                    );
                }
            }
        }
        let l = FrameList::parse("0..10").unwrap();
        let s = |i, mode| {
            l.shard(Shard::new(i, 3, mode).unwrap())
                .unwrap()
                .iter()
                .collect::<Vec<_>>()
        };
        assert_eq!(s(1, ShardMode::Interleave), [1, 4, 7]);
        assert_eq!(s(0, ShardMode::Chunk), [0, 1, 2, 3]);
        assert_eq!(s(2, ShardMode::Chunk), [7, 8, 9]);
    }

    #[test]
    fn shards_from_scheduler_variables() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let get = |pairs: &'static [(&'static str, &'static str)], count| {
            Shard::from_env(&env(pairs), count, ShardMode::Interleave)
        };
        let shard = |i, n| Ok(Some(Shard::new(i, n, ShardMode::Interleave).unwrap()));
        assert_eq!(get(&[], None), Ok(None));
        assert_eq!(
            get(
                &[
                    ("SLURM_ARRAY_TASK_ID", "2"),
                    ("SLURM_ARRAY_TASK_COUNT", "4")
                ],
                None
            ),
            shard(2, 4)
        );
        assert_eq!(
            get(
                &[
                    ("SLURM_ARRAY_TASK_ID", "12"),
                    ("SLURM_ARRAY_TASK_MIN", "10"),
                    ("SLURM_ARRAY_TASK_MAX", "13")
                ],
                None
            ),
            shard(2, 4)
        );
        assert_eq!(
            get(
                &[("JOB_COMPLETION_INDEX", "1"), ("KINESCOPE_SHARDS", "3")],
                None
            ),
            shard(1, 3)
        );
        assert_eq!(get(&[("JOB_COMPLETION_INDEX", "1")], Some(3)), shard(1, 3));
        for (pairs, count, message) in [
            (
                &[("SLURM_ARRAY_TASK_ID", "2")][..],
                None,
                "SLURM_ARRAY_TASK_ID=2 is set without SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_MAX: the shard count is unknown",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "4"),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ][..],
                None,
                "Slurm array: shard 4 of 4 does not exist (shards count from 0 to 3)",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "x"),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ][..],
                None,
                "SLURM_ARRAY_TASK_ID=x is not a whole number",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "1"),
                    ("SLURM_ARRAY_TASK_MIN", "0"),
                    ("SLURM_ARRAY_TASK_MAX", "9"),
                    ("SLURM_ARRAY_TASK_COUNT", "5"),
                ][..],
                None,
                "SLURM_ARRAY_TASK_COUNT=5 disagrees with SLURM_ARRAY_TASK_MIN=0..SLURM_ARRAY_TASK_MAX=9 (an array with gaps or a step: give --shard I/N)",
            ),
            (
                &[
                    ("SLURM_ARRAY_TASK_ID", "1"),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ][..],
                Some(3),
                "the Slurm array has 4 tasks but 3 shards were asked for",
            ),
            (
                &[("JOB_COMPLETION_INDEX", "1")][..],
                None,
                "JOB_COMPLETION_INDEX=1 is set but the shard count is not: give --shards N or set KINESCOPE_SHARDS (the Job's completions)",
            ),
            (
                &[("JOB_COMPLETION_INDEX", "3"), ("KINESCOPE_SHARDS", "3")][..],
                None,
                "JOB_COMPLETION_INDEX: shard 3 of 3 does not exist (shards count from 0 to 2)",
            ),
            (
                &[("JOB_COMPLETION_INDEX", "0"), ("KINESCOPE_SHARDS", "3")][..],
                Some(4),
                "--shards 4 and KINESCOPE_SHARDS=3 disagree",
            ),
            (
                &[("JOB_COMPLETION_INDEX", "0"), ("SLURM_ARRAY_TASK_ID", "0")][..],
                None,
                "both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set: say which shard this is with --shard I/N",
            ),
            (
                &[("KINESCOPE_SHARDS", "3")][..],
                None,
                "3 shards, but which one is this? Give --shard I/3, or run it as a Slurm array task or a Kubernetes Indexed Job",
            ),
        ] {
            let pairs: &'static [(&'static str, &'static str)] =
                Box::leak(pairs.to_vec().into_boxed_slice());
            assert_eq!(get(pairs, count), Err(message.to_string()), "{pairs:?}");
        }
        assert_eq!(
            Shard::parse("1/3", ShardMode::Chunk),
            Ok(Shard::new(1, 3, ShardMode::Chunk).unwrap())
        );
        assert_eq!(
            Shard::parse("3/3", ShardMode::Chunk).unwrap_err(),
            "`3/3`: shard 3 of 3 does not exist (shards count from 0 to 2)"
        );
        assert_eq!(
            Shard::parse("1", ShardMode::Chunk).unwrap_err(),
            "`1`: a shard is written I/N (shard I of N, from 0)"
        );
        assert_eq!(
            Shard::parse("0/0", ShardMode::Chunk).unwrap_err(),
            "`0/0`: 0 shards"
        );
    }
}
