//! `--shard I/N`: the inputs whose key (the run id, a hex BLAKE3; for an input that cannot be
//! read, the BLAKE3 of its path) taken as a number is `I - 1` modulo `N`. The share depends on
//! content only, not on the order or the machine, so N shards (a Slurm array, a Kubernetes
//! Indexed Job) run disjoint parts of one batch into one output folder and together run all of
//! it; two inputs of the same content fall into the same shard.

use super::BatchError;

/// Shard `index` (1-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole batch.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N` with 1 ≤ I ≤ N.
    pub fn parse(text: &str) -> Result<Shard, BatchError> {
        let bad = |reason| BatchError::Shard {
            given: text.to_string(),
            reason,
        };
        let (i, n) = text.split_once('/').ok_or(bad("expected I/N, e.g. 2/8"))?;
        let index: u64 = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let count: u64 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if count == 0 {
            return Err(bad("N must be at least 1"));
        }
        if index == 0 || index > count {
            return Err(bad("I must be between 1 and N"));
        }
        Ok(Shard { index, count })
    }

    /// Whether the input of hex key `key` is this shard's.
    pub fn takes(&self, key: &str) -> bool {
        let prefix = key.get(..16).unwrap_or(key);
        let value = u64::from_str_radix(prefix, 16).unwrap_or_else(|_| {
            let h = blake3::hash(key.as_bytes());
            u64::from_le_bytes(h.as_bytes()[..8].try_into().unwrap_or([0; 8]))
        });
        value % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert_eq!(Shard::parse("2/8").unwrap(), Shard { index: 2, count: 8 });
        for (text, msg) in [
            ("3", "--shard \"3\": expected I/N, e.g. 2/8"),
            ("0/4", "--shard \"0/4\": I must be between 1 and N"),
            ("5/4", "--shard \"5/4\": I must be between 1 and N"),
            ("1/0", "--shard \"1/0\": N must be at least 1"),
            ("a/4", "--shard \"a/4\": I is not a whole number"),
        ] {
            assert_eq!(Shard::parse(text).unwrap_err().to_string(), msg);
        }
    }

    #[test]
    fn shards_partition_the_keys() {
        let keys: Vec<String> = (0..200u32)
            .map(|i| blake3::hash(&i.to_le_bytes()).to_hex().to_string())
            .collect();
        let n = 5;
        let mut counts = vec![0; n as usize];
        for k in &keys {
            let owners: Vec<u64> = (1..=n)
                .filter(|&i| Shard { index: i, count: n }.takes(k))
                .collect();
            assert_eq!(owners.len(), 1, "{k} is in exactly one shard");
            counts[(owners[0] - 1) as usize] += 1;
        }
        assert!(
            counts.iter().all(|&c| c > 20),
            "shares are even: {counts:?}"
        );
    }
}
