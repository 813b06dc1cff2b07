//! CSV records appended to a byte buffer exactly as a default `csv::Writer` writes them (comma
//! delimiter, `\n` terminator, quotes only where necessary), without a writer's state machine
//! per field: PRED.csv's records, a few million fields a second on one core. The rule, as
//! csv-core's `QuoteStyle::Necessary` applies it: a field holding a comma, a quote, CR or LF is
//! quoted, its quotes doubled; every other field is written as it is. (csv also quotes a record
//! of one empty field, `""`; a PRED.csv record always has more than one.)

/// One record being appended to `out`.
pub(crate) struct Record<'a> {
    out: &'a mut Vec<u8>,
    first: bool,
}

impl<'a> Record<'a> {
    pub(crate) fn new(out: &'a mut Vec<u8>) -> Record<'a> {
        Record { out, first: true }
    }

    #[inline]
    fn separate(&mut self) {
        if !self.first {
            self.out.push(b',');
        }
        self.first = false;
    }

    /// A field, quoted if it must be.
    #[inline]
    pub(crate) fn field(&mut self, text: &[u8]) {
        self.separate();
        if text
            .iter()
            .any(|&b| matches!(b, b',' | b'"' | b'\r' | b'\n'))
        {
            self.out.push(b'"');
            for &b in text {
                if b == b'"' {
                    self.out.push(b'"');
                }
                self.out.push(b);
            }
            self.out.push(b'"');
        } else {
            self.out.extend_from_slice(text);
        }
    }

    /// A number, as std's `Display` writes it ([`crate::decimal::push_f64`]; never quoted: its
    /// text is digits, `-`, `.`, `NaN` or `inf`).
    #[inline]
    pub(crate) fn number(&mut self, v: f64) {
        self.separate();
        crate::decimal::push_f64(self.out, v);
    }

    /// The record's terminator.
    pub(crate) fn end(self) {
        self.out.push(b'\n');
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use soilbin_model::rng::SplitMix64;

    /// Against csv's own writer (the independent value): fields of every byte that matters to
    /// quoting, empty fields, numbers, records of several widths.
    #[test]
    fn writes_what_csv_writes() {
        let alphabet: &[u8] = b"ab,\"\r\n x1.-";
        let mut rng = SplitMix64::new(7);
        let mut ours = Vec::new();
        let mut theirs = csv::WriterBuilder::new()
            .flexible(true)
            .from_writer(Vec::new());
        for _ in 0..2000 {
            let width = 2 + rng.below(6);
            let mut record = Record::new(&mut ours);
            let mut fields = Vec::new();
            for _ in 0..width {
                if rng.below(3) == 0 {
                    let v = f64::from_bits(rng.next_u64());
                    record.number(v);
                    fields.push(format!("{v}").into_bytes());
                } else {
                    let len = rng.below(5);
                    let f: Vec<u8> = (0..len)
                        .map(|_| alphabet[rng.below(alphabet.len())])
                        .collect();
                    record.field(&f);
                    fields.push(f);
                }
            }
            record.end();
            theirs.write_record(&fields).unwrap();
        }
        assert_eq!(ours, theirs.into_inner().unwrap());
    }
}
