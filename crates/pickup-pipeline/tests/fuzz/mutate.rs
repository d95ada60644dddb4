//! Seeded mutations of scenario text: numbers to extremes, keys deleted, duplicated or
//! misspelt, types swapped, arrays shortened or lengthened, unicode.

use rand_chacha::ChaCha8Rng;
use rand_core::RngCore as _;

/// Values a number is replaced by: zeros, the smallest subnormal, the largest magnitudes,
/// NaN-like and infinite spellings, negatives, integers in other bases, underscores.
const EXTREMES: &[&str] = &[
    "0",
    "-0.0",
    "5e-324",
    "1e-300",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "\"nan\"",
    "\"NaN\"",
    "-1",
    "-5",
    "1e6",
    "1e20",
    "100000",
    "0x10",
    "0o7",
    "0b11",
    "1_000",
    "2",
    "0.5",
    "3",
];

/// Values a whole right-hand side is replaced by (type swaps).
const SWAPS: &[&str] = &[
    "\"text\"",
    "true",
    "[]",
    "[1, 2]",
    "[[1, 2], [3]]",
    "{ a = 1 }",
    "1",
    "-1.5",
    "\"\"",
    "1979-05-27",
    "\"é\u{202e}日本\"",
];

/// Unicode fragments inserted into keys and strings.
const UNICODE: &[&str] = &[
    "é", "\u{202e}", "日本", "\u{0}", "\u{feff}", "🙂", "\u{301}",
];

/// What one mutation did, for the figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum Kind {
    Extreme,
    DeleteLine,
    DuplicateLine,
    TypoKey,
    SwapType,
    ShortenArray,
    LengthenArray,
    Unicode,
    SwapLines,
    Scale,
}

/// The kinds drawn, with repeats as weights: numbers (extremes and rescaled values) most,
/// since most other kinds make a file the loader rejects.
pub(crate) const KINDS: [Kind; 16] = [
    Kind::Extreme,
    Kind::Extreme,
    Kind::Extreme,
    Kind::Scale,
    Kind::Scale,
    Kind::Scale,
    Kind::Scale,
    Kind::Extreme,
    Kind::DeleteLine,
    Kind::DuplicateLine,
    Kind::TypoKey,
    Kind::SwapType,
    Kind::ShortenArray,
    Kind::LengthenArray,
    Kind::Unicode,
    Kind::SwapLines,
];

/// Factors a number is multiplied by (valid but unusual values).
const FACTORS: &[f64] = &[
    0.5, 0.9, 0.99, 1.01, 1.1, 2.0, 10.0, 1e3, 1e-3, 1e6, 1e-6, -1.0,
];

pub(crate) fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    // n is small: the modulo bias is irrelevant for a fuzzer.
    (rng.next_u64() % (n.max(1) as u64)) as usize
}

fn pick<'a>(rng: &mut ChaCha8Rng, items: &[&'a str]) -> &'a str {
    items[below(rng, items.len())]
}

/// Byte ranges of number-like tokens in `line` (digits with sign, dot, exponent).
fn numbers(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let code_end = line.find('#').unwrap_or(line.len());
    let mut out = Vec::new();
    let mut i = 0;
    while i < code_end {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        let inside_word =
            i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.');
        if starts && !inside_word {
            let s = i;
            i += 1;
            while i < code_end
                && (b[i].is_ascii_digit()
                    || matches!(b[i], b'.' | b'e' | b'E' | b'_' | b'x' | b'o' | b'b')
                    || (matches!(b[i], b'-' | b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// Lines that assign a key (`key = value`), by index.
fn assignments(lines: &[String]) -> Vec<usize> {
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| {
            let t = l.trim_start();
            !t.starts_with('#') && !t.starts_with('[') && t.contains('=')
        })
        .map(|(i, _)| i)
        .collect()
}

/// Applies one mutation of a random kind to `lines`; returns its kind.
pub(crate) fn mutate(rng: &mut ChaCha8Rng, lines: &mut Vec<String>) -> Kind {
    let kind = KINDS[below(rng, KINDS.len())];
    if lines.is_empty() {
        lines.push(String::new());
    }
    let assigns = assignments(lines);
    let any = below(rng, lines.len());
    let target = if assigns.is_empty() {
        any
    } else {
        assigns[below(rng, assigns.len())]
    };
    match kind {
        Kind::Extreme => {
            let with_numbers: Vec<usize> = (0..lines.len())
                .filter(|&i| !numbers(&lines[i]).is_empty())
                .collect();
            if let Some(&i) = with_numbers.get(below(rng, with_numbers.len())) {
                let spans = numbers(&lines[i]);
                let (s, e) = spans[below(rng, spans.len())];
                let value = pick(rng, EXTREMES);
                lines[i].replace_range(s..e, value);
            }
        }
        Kind::Scale => {
            let with_numbers: Vec<usize> = (0..lines.len())
                .filter(|&i| !numbers(&lines[i]).is_empty())
                .collect();
            if let Some(&i) = with_numbers.get(below(rng, with_numbers.len())) {
                let spans = numbers(&lines[i]);
                let (s, e) = spans[below(rng, spans.len())];
                if let Ok(x) = lines[i][s..e].parse::<f64>() {
                    let factor = FACTORS[below(rng, FACTORS.len())];
                    lines[i].replace_range(s..e, &format!("{:?}", x * factor));
                }
            }
        }
        Kind::DeleteLine => {
            lines.remove(any);
        }
        Kind::DuplicateLine => {
            let line = lines[target].clone();
            lines.insert(target + 1, line);
        }
        Kind::TypoKey => {
            let line = &mut lines[target];
            if let Some(eq) = line.find('=') {
                let key_len = line[..eq].trim_end().len();
                if key_len > 0 {
                    let at = below(rng, key_len);
                    if line.is_char_boundary(at) && line.is_char_boundary(at + 1) {
                        let c = [b'x', b'_', b'.', b'-', b'"', b' '][below(rng, 6)] as char;
                        line.replace_range(at..at + 1, &c.to_string());
                    }
                }
            }
        }
        Kind::SwapType => {
            let line = &mut lines[target];
            if let Some(eq) = line.find('=') {
                let value = pick(rng, SWAPS);
                line.replace_range(eq + 1.., &format!(" {value}"));
            }
        }
        Kind::ShortenArray | Kind::LengthenArray => {
            let with_arrays: Vec<usize> = (0..lines.len())
                .filter(|&i| {
                    lines[i].contains('[') && lines[i].contains(']') && lines[i].contains('=')
                })
                .collect();
            if let Some(&i) = with_arrays.get(below(rng, with_arrays.len())) {
                let line = &mut lines[i];
                if let (Some(open), Some(close)) = (line.find('['), line.find(']'))
                    && open < close
                {
                    if kind == Kind::ShortenArray {
                        let inner = &line[open + 1..close];
                        let cut = inner.rfind(',').map_or(0, |c| c);
                        let kept = inner[..cut].to_string();
                        line.replace_range(open + 1..close, &kept);
                    } else {
                        let extra = [", 7", ", 0", ", -1e308", ", nan", ", 1, 2, 3, 4, 5, 6"]
                            [below(rng, 5)];
                        line.insert_str(close, extra);
                    }
                }
            }
        }
        Kind::Unicode => {
            let line = &mut lines[any];
            let mut at = below(rng, line.len() + 1);
            while !line.is_char_boundary(at) {
                at -= 1;
            }
            line.insert_str(at, pick(rng, UNICODE));
        }
        Kind::SwapLines => {
            let other = below(rng, lines.len());
            lines.swap(any, other);
        }
    }
    kind
}

/// `base` with one to three mutations; the kinds applied.
pub(crate) fn mutated(rng: &mut ChaCha8Rng, base: &str) -> (String, Vec<Kind>) {
    let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
    // One mutation mostly, sometimes two or three.
    let n = [1, 1, 1, 1, 1, 1, 2, 2, 2, 3][below(rng, 10)];
    let kinds = (0..n).map(|_| mutate(rng, &mut lines)).collect();
    (lines.join("\n") + "\n", kinds)
}
