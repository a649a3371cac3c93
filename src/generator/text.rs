//! Text encoding: `tokenizer.json` through the `tokenizers` crate, then `text_encoder.onnx`,
//! with truncation to the bundle's token limit and a small LRU cache of recent prompts.

use std::collections::VecDeque;
use std::path::Path;

use ort::value::TensorRef;
use parking_lot::Mutex;

use super::bundle::TextEncoderSpec;
use crate::error::{Error, Result};

/// Longest prompt accepted, in bytes (longer prompts are an error, not a truncation: the
/// tokenizer's cost grows with the text, the token limit applies after it).
pub const MAX_TEXT_BYTES: usize = 64 * 1024;

/// How many recent prompt embeddings are kept.
pub const CACHE_SIZE: usize = 16;

/// What encoding a prompt produced, besides the embedding.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct TextInfo {
    /// Tokens fed to the encoder (special tokens included, after truncation).
    pub tokens: usize,
    /// Tokens the full prompt would have needed (equal to `tokens` unless truncated).
    pub tokens_full: usize,
    /// Whether the prompt was cut to the encoder's `max_tokens`.
    pub truncated: bool,
    /// Whether the embedding came from the cache.
    pub cached: bool,
}

/// A cached prompt: text, embedding, tokenization facts.
type CacheEntry = (String, std::sync::Arc<[f32]>, TextInfo);

/// The prompt encoder of one bundle (the ONNX session itself lives in the bundle).
pub struct TextEncoder {
    tokenizer: tokenizers::Tokenizer,
    spec: TextEncoderSpec,
    cache: Mutex<VecDeque<CacheEntry>>,
}

impl std::fmt::Debug for TextEncoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TextEncoder").field("model", &self.spec.model).finish()
    }
}

impl TextEncoder {
    /// Loads `tokenizer.json` at `path` for the encoder described by `spec`.
    pub fn new(path: &Path, spec: &TextEncoderSpec) -> Result<TextEncoder> {
        let mut tokenizer = tokenizers::Tokenizer::from_file(path)
            .map_err(|e| Error::Model(format!("{}: cannot read tokenizer: {e}", path.display())))?;
        tokenizer.with_padding(None);
        tokenizer
            .with_truncation(None)
            .map_err(|e| Error::Model(format!("{}: tokenizer setup failed: {e}", path.display())))?;
        Ok(TextEncoder { tokenizer, spec: spec.clone(), cache: Mutex::new(VecDeque::new()) })
    }

    /// Normalizes and checks a prompt: trimmed, non-empty, not absurdly long.
    pub fn check_prompt(text: &str) -> Result<&str> {
        if text.len() > MAX_TEXT_BYTES {
            return Err(Error::Limit(format!(
                "prompt is {} bytes; the limit is {MAX_TEXT_BYTES}",
                text.len()
            )));
        }
        let t = text.trim();
        if t.is_empty() {
            return Err(Error::invalid("the prompt is empty; describe the interaction in words"));
        }
        if t.contains('\0') {
            return Err(Error::invalid("the prompt contains a NUL character"));
        }
        Ok(t)
    }

    /// Token ids and mask for `text`, truncated to `max_tokens` (keeping the final special
    /// token, e.g. `[SEP]`, when the tokenizer adds one).
    pub fn tokenize(&self, text: &str) -> Result<(Vec<i64>, Vec<i64>, usize)> {
        let enc = self
            .tokenizer
            .encode(text, true)
            .map_err(|e| Error::invalid(format!("cannot tokenize the prompt: {e}")))?;
        let ids = enc.get_ids();
        let special = enc.get_special_tokens_mask();
        let full = ids.len();
        let max = self.spec.max_tokens;
        let mut out: Vec<i64> = ids.iter().map(|&i| i as i64).collect();
        if full > max {
            let last_special = special.last().copied() == Some(1);
            if last_special {
                let last = out[full - 1];
                out.truncate(max - 1);
                out.push(last);
            } else {
                out.truncate(max);
            }
        }
        if out.is_empty() {
            return Err(Error::invalid("the prompt produced no tokens"));
        }
        let mask = vec![1i64; out.len()];
        Ok((out, mask, full))
    }

    /// The embedding (`dim` values) of `text` (already checked), running the encoder session
    /// unless the prompt is in the cache.
    pub fn encode(
        &self,
        session: &Mutex<ort::session::Session>,
        text: &str,
    ) -> Result<(std::sync::Arc<[f32]>, TextInfo)> {
        {
            let mut cache = self.cache.lock();
            if let Some(i) = cache.iter().position(|(t, _, _)| t == text) {
                let entry = cache.remove(i).expect("index in range");
                let out = (entry.1.clone(), TextInfo { cached: true, ..entry.2.clone() });
                cache.push_front(entry);
                return Ok(out);
            }
        }
        let (ids, mask, full) = self.tokenize(text)?;
        let n = ids.len();
        let shape = [1usize, n];
        let ids_t = TensorRef::from_array_view((shape, ids.as_slice()))
            .map_err(|e| Error::Runtime(format!("text encoder input: {e}")))?;
        let mask_t = TensorRef::from_array_view((shape, mask.as_slice()))
            .map_err(|e| Error::Runtime(format!("text encoder input: {e}")))?;
        let mut s = session.lock();
        let outputs = s
            .run(ort::inputs![
                self.spec.inputs[0].as_str() => ids_t,
                self.spec.inputs[1].as_str() => mask_t,
            ])
            .map_err(|e| Error::Runtime(format!("text encoder failed: {e}")))?;
        let (shape, data) = outputs
            .get(self.spec.output.as_str())
            .ok_or_else(|| Error::Model(format!("text encoder has no output {:?}", self.spec.output)))?
            .try_extract_tensor::<f32>()
            .map_err(|e| Error::Runtime(format!("text encoder output: {e}")))?;
        if data.len() != self.spec.dim || shape.len() != 2 {
            return Err(Error::Model(format!(
                "text encoder returned shape {shape:?}, expected [1, {}]",
                self.spec.dim
            )));
        }
        if data.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("text encoder returned a non-finite embedding".into()));
        }
        let emb: std::sync::Arc<[f32]> = data.into();
        drop(outputs);
        drop(s);
        let info = TextInfo { tokens: n, tokens_full: full, truncated: full > n, cached: false };
        let mut cache = self.cache.lock();
        cache.push_front((text.to_string(), emb.clone(), info.clone()));
        cache.truncate(CACHE_SIZE);
        Ok((emb, info))
    }
}
