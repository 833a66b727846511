//! A finished episode encoded as the messages of its chunk.

use crate::schema::EpisodeHeader;

/// A finished episode, encoded and ready to write.
#[derive(Clone, Debug)]
pub struct EncodedEpisode {
    /// The header (kept for the summary).
    pub header: EpisodeHeader,
    /// The encoded header message.
    pub header_bytes: Vec<u8>,
    /// Encoded step messages with their step number, in (step, agent) order.
    pub steps: Vec<(u32, Vec<u8>)>,
}

impl EncodedEpisode {
    /// Encodes a header and its steps.
    pub fn new(header: EpisodeHeader, steps: &[crate::schema::StepRecord]) -> Self {
        let mut header_bytes = Vec::with_capacity(128);
        header.encode(&mut header_bytes);
        let steps = steps
            .iter()
            .map(|s| {
                let mut b = Vec::new();
                s.encode(&mut b);
                (s.t, b)
            })
            .collect();
        Self {
            header,
            header_bytes,
            steps,
        }
    }

    /// Bytes of the encoded messages (before compression).
    pub fn raw_bytes(&self) -> usize {
        self.header_bytes.len() + self.steps.iter().map(|(_, b)| b.len()).sum::<usize>()
    }
}
