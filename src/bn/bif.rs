//! The BIF format of the bnlearn repository (Cozman's Bayesian Interchange Format), read and
//! written; `.gz` files are decompressed.
//!
//! A `table` entry for a variable with parents lists the values with the variable's own state
//! varying slowest (pgmpy's reading); `default` fills every configuration not given by a
//! `(states) values;` row. Rows must sum to 1 within [`super::network::ROW_SUM_TOLERANCE`] and
//! are then rescaled to sum to 1 ([`Network::normalise_rows`]). `property` lines are accepted and ignored. Errors name the file, the
//! line and the offending token.

use super::network::{Network, Variable};
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// A malformed or unreadable BIF file.
#[derive(Debug, thiserror::Error)]
pub enum BifError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}: {message}")]
    Syntax {
        file: String,
        line: usize,
        message: String,
    },
    #[error("{file}: {message}")]
    Invalid { file: String, message: String },
}

#[derive(Clone, Debug, PartialEq)]
struct Token {
    text: String,
    line: usize,
}

fn tokenize(text: &str) -> Vec<Token> {
    let mut out = Vec::new();
    let chars: Vec<char> = text.chars().collect();
    let (mut i, mut line) = (0, 1);
    while i < chars.len() {
        let c = chars[i];
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if c == '/' && chars.get(i + 1) == Some(&'/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && chars.get(i + 1) == Some(&'*') {
            i += 2;
            while i < chars.len() && !(chars[i] == '*' && chars.get(i + 1) == Some(&'/')) {
                if chars[i] == '\n' {
                    line += 1;
                }
                i += 1;
            }
            i += 2;
        } else if "{}()[],;|".contains(c) {
            out.push(Token {
                text: c.to_string(),
                line,
            });
            i += 1;
        } else {
            let start = i;
            while i < chars.len() && !chars[i].is_whitespace() && !"{}()[],;|".contains(chars[i]) {
                i += 1;
            }
            out.push(Token {
                text: chars[start..i].iter().collect(),
                line,
            });
        }
    }
    out
}

struct Parser<'a> {
    toks: Vec<Token>,
    pos: usize,
    file: &'a str,
}

impl Parser<'_> {
    fn err<T>(&self, message: String) -> Result<T, BifError> {
        let line = self
            .toks
            .get(self.pos)
            .or(self.toks.last())
            .map_or(1, |t| t.line);
        Err(BifError::Syntax {
            file: self.file.into(),
            line,
            message,
        })
    }

    fn peek(&self) -> Option<&str> {
        self.toks.get(self.pos).map(|t| t.text.as_str())
    }

    fn next(&mut self, what: &str) -> Result<String, BifError> {
        match self.toks.get(self.pos) {
            Some(t) => {
                self.pos += 1;
                Ok(t.text.clone())
            }
            None => self.err(format!("unexpected end of file, expected {what}")),
        }
    }

    fn expect(&mut self, tok: &str) -> Result<(), BifError> {
        match self.peek() {
            Some(t) if t == tok => {
                self.pos += 1;
                Ok(())
            }
            Some(t) => {
                let t = t.to_string();
                self.err(format!("expected '{tok}', found '{t}'"))
            }
            None => self.err(format!("unexpected end of file, expected '{tok}'")),
        }
    }

    fn word(&mut self, what: &str) -> Result<String, BifError> {
        let t = self.next(what)?;
        if t.len() == 1 && "{}()[],;|".contains(t.as_str()) {
            self.pos -= 1;
            return self.err(format!("expected {what}, found '{t}'"));
        }
        Ok(t)
    }

    fn number(&mut self) -> Result<f64, BifError> {
        let t = self.word("a probability")?;
        match t.parse::<f64>() {
            Ok(v) => Ok(v),
            Err(_) => {
                self.pos -= 1;
                self.err(format!("'{t}' is not a number"))
            }
        }
    }

    /// Skips `property …;`.
    fn skip_property(&mut self) -> Result<(), BifError> {
        while self.next("';' ending the property")? != ";" {}
        Ok(())
    }

    /// `a, b, c` up to (not including) `close`.
    fn list(&mut self, close: &str, what: &str) -> Result<Vec<String>, BifError> {
        let mut items = vec![self.word(what)?];
        while self.peek() == Some(",") {
            self.pos += 1;
            items.push(self.word(what)?);
        }
        self.expect(close)?;
        Ok(items)
    }

    /// Numbers separated by commas up to `;`.
    fn numbers(&mut self) -> Result<Vec<f64>, BifError> {
        let mut v = vec![self.number()?];
        while self.peek() == Some(",") {
            self.pos += 1;
            v.push(self.number()?);
        }
        self.expect(";")?;
        Ok(v)
    }
}

/// One `probability` block as written.
struct ProbBlock {
    child: usize,
    parents: Vec<usize>,
    line: usize,
    table: Option<Vec<f64>>,
    default: Option<Vec<f64>>,
    rows: Vec<(Vec<String>, Vec<f64>, usize)>,
}

/// Parses BIF text; `file` names the source in errors.
pub fn parse_bif(text: &str, file: &str) -> Result<Network, BifError> {
    let mut p = Parser {
        toks: tokenize(text),
        pos: 0,
        file,
    };
    let mut name = String::from("unknown");
    let mut vars: Vec<Variable> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut blocks: Vec<ProbBlock> = Vec::new();
    while let Some(t) = p.peek() {
        match t {
            "network" => {
                p.pos += 1;
                name = p.word("the network name")?;
                p.expect("{")?;
                while p.peek() != Some("}") {
                    match p.peek() {
                        Some("property") => p.skip_property()?,
                        Some(t) => {
                            let t = t.to_string();
                            return p.err(format!("expected 'property' or '}}', found '{t}'"));
                        }
                        None => return p.err("unexpected end of file in the network block".into()),
                    }
                }
                p.pos += 1;
            }
            "variable" => {
                p.pos += 1;
                let line = p.toks[p.pos.min(p.toks.len() - 1)].line;
                let vname = p.word("a variable name")?;
                p.expect("{")?;
                let mut states = None;
                while p.peek() != Some("}") {
                    match p.peek() {
                        Some("property") => p.skip_property()?,
                        Some("type") => {
                            p.pos += 1;
                            p.expect("discrete")?;
                            p.expect("[")?;
                            let n = p.word("the number of states")?;
                            let Ok(n) = n.parse::<usize>() else {
                                p.pos -= 1;
                                return p.err(format!("'{n}' is not a number of states"));
                            };
                            p.expect("]")?;
                            p.expect("{")?;
                            let s = p.list("}", "a state name")?;
                            p.expect(";")?;
                            if s.len() != n {
                                return p.err(format!(
                                    "variable '{vname}' declares {n} states but lists {}",
                                    s.len()
                                ));
                            }
                            states = Some(s);
                        }
                        Some(t) => {
                            let t = t.to_string();
                            return p
                                .err(format!("expected 'type', 'property' or '}}', found '{t}'"));
                        }
                        None => return p.err("unexpected end of file in a variable block".into()),
                    }
                }
                p.pos += 1;
                let Some(states) = states else {
                    return Err(BifError::Syntax {
                        file: file.into(),
                        line,
                        message: format!("variable '{vname}' has no 'type discrete' line"),
                    });
                };
                for (i, s) in states.iter().enumerate() {
                    if states[..i].contains(s) {
                        return Err(BifError::Syntax {
                            file: file.into(),
                            line,
                            message: format!("variable '{vname}' lists state '{s}' twice"),
                        });
                    }
                }
                if index.insert(vname.clone(), vars.len()).is_some() {
                    return Err(BifError::Syntax {
                        file: file.into(),
                        line,
                        message: format!("variable '{vname}' is declared twice"),
                    });
                }
                vars.push(Variable {
                    name: vname,
                    states,
                });
            }
            "probability" => {
                p.pos += 1;
                let line = p.toks[p.pos.min(p.toks.len() - 1)].line;
                p.expect("(")?;
                let lookup = |p: &Parser, n: &str| -> Result<usize, BifError> {
                    index
                        .get(n)
                        .copied()
                        .map_or_else(|| p.err(format!("unknown variable '{n}'")), Ok)
                };
                let cname = p.word("a variable name")?;
                let child = lookup(&p, &cname)?;
                let parents = if p.peek() == Some("|") {
                    p.pos += 1;
                    let names = p.list(")", "a parent name")?;
                    names
                        .iter()
                        .map(|n| lookup(&p, n))
                        .collect::<Result<Vec<_>, _>>()?
                } else {
                    p.expect(")")?;
                    Vec::new()
                };
                p.expect("{")?;
                let mut block = ProbBlock {
                    child,
                    parents,
                    line,
                    table: None,
                    default: None,
                    rows: Vec::new(),
                };
                while p.peek() != Some("}") {
                    match p.peek() {
                        Some("property") => p.skip_property()?,
                        Some("table") => {
                            p.pos += 1;
                            block.table = Some(p.numbers()?);
                        }
                        Some("default") => {
                            p.pos += 1;
                            block.default = Some(p.numbers()?);
                        }
                        Some("(") => {
                            p.pos += 1;
                            let row_line = p.toks[p.pos.min(p.toks.len() - 1)].line;
                            let states = p.list(")", "a parent state")?;
                            block.rows.push((states, p.numbers()?, row_line));
                        }
                        Some(t) => {
                            let t = t.to_string();
                            return p.err(format!(
                                "expected 'table', 'default', '(' or '}}', found '{t}'"
                            ));
                        }
                        None => {
                            return p.err("unexpected end of file in a probability block".into());
                        }
                    }
                }
                p.pos += 1;
                blocks.push(block);
            }
            other => {
                let other = other.to_string();
                return p.err(format!(
                    "expected 'network', 'variable' or 'probability', found '{other}'"
                ));
            }
        }
    }
    assemble(name, vars, blocks, file)
}

fn assemble(
    name: String,
    vars: Vec<Variable>,
    blocks: Vec<ProbBlock>,
    file: &str,
) -> Result<Network, BifError> {
    let n = vars.len();
    let mut parents: Vec<Option<Vec<usize>>> = vec![None; n];
    let mut cpts: Vec<Vec<f64>> = vec![Vec::new(); n];
    let syntax = |line: usize, message: String| BifError::Syntax {
        file: file.into(),
        line,
        message,
    };
    for b in blocks {
        let cname = &vars[b.child].name;
        if parents[b.child].is_some() {
            return Err(syntax(
                b.line,
                format!("a second probability block for '{cname}'"),
            ));
        }
        let r = vars[b.child].card();
        let cards: Vec<usize> = b.parents.iter().map(|&p| vars[p].card()).collect();
        let q: usize = cards.iter().product();
        let mut table = vec![f64::NAN; q * r];
        if let Some(d) = &b.default {
            if d.len() != r {
                return Err(syntax(
                    b.line,
                    format!("'{cname}': default has {} values for {r} states", d.len()),
                ));
            }
            for j in 0..q {
                table[j * r..(j + 1) * r].copy_from_slice(d);
            }
        }
        if let Some(t) = &b.table {
            if t.len() != q * r {
                return Err(syntax(
                    b.line,
                    format!("'{cname}': table has {} values, {q} × {r} needed", t.len()),
                ));
            }
            // Listed with the child's state slowest.
            for k in 0..r {
                for j in 0..q {
                    table[j * r + k] = t[k * q + j];
                }
            }
        }
        for (states, values, line) in &b.rows {
            if states.len() != b.parents.len() {
                return Err(syntax(
                    *line,
                    format!(
                        "'{cname}': {} parent states for {} parents",
                        states.len(),
                        b.parents.len()
                    ),
                ));
            }
            let mut j = 0;
            for ((s, &pv), &card) in states.iter().zip(&b.parents).zip(&cards) {
                let Some(k) = vars[pv].states.iter().position(|x| x == s) else {
                    return Err(syntax(
                        *line,
                        format!("'{s}' is not a state of '{}'", vars[pv].name),
                    ));
                };
                j = j * card + k;
            }
            if values.len() != r {
                return Err(syntax(
                    *line,
                    format!("'{cname}': {} values for {r} states", values.len()),
                ));
            }
            table[j * r..(j + 1) * r].copy_from_slice(values);
        }
        if let Some(j) = (0..q).find(|&j| table[j * r].is_nan()) {
            return Err(syntax(
                b.line,
                format!("'{cname}': no probabilities for parent configuration {j}"),
            ));
        }
        parents[b.child] = Some(b.parents);
        cpts[b.child] = table;
    }
    let parents: Vec<Vec<usize>> = parents
        .into_iter()
        .enumerate()
        .map(|(v, p)| {
            p.ok_or_else(|| BifError::Invalid {
                file: file.into(),
                message: format!("variable '{}' has no probability block", vars[v].name),
            })
        })
        .collect::<Result<_, _>>()?;
    let mut net = Network {
        name,
        vars,
        parents,
        cpts,
    };
    net.validate().map_err(|message| BifError::Invalid {
        file: file.into(),
        message,
    })?;
    net.normalise_rows();
    Ok(net)
}

/// Reads a BIF file (gzip-compressed when it starts with the gzip magic bytes).
pub fn read_bif(path: &Path) -> Result<Network, BifError> {
    let file = path.display().to_string();
    let io = |source| BifError::Io {
        file: file.clone(),
        source,
    };
    let bytes = std::fs::read(path).map_err(io)?;
    let text = if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut s = String::new();
        flate2::read::GzDecoder::new(&bytes[..])
            .read_to_string(&mut s)
            .map_err(io)?;
        s
    } else {
        String::from_utf8(bytes).map_err(|e| io(std::io::Error::other(e)))?
    };
    parse_bif(&text, &file)
}

/// `name` with `_` for each character that `refused(c, next)` refuses (an empty name `_`).
fn replaced(name: &str, refused: impl Fn(char, Option<char>) -> bool) -> String {
    let mut chars = name.chars().peekable();
    let mut w = String::with_capacity(name.len());
    while let Some(c) = chars.next() {
        w.push(if refused(c, chars.peek().copied()) {
            '_'
        } else {
            c
        });
    }
    if w.is_empty() { "_".into() } else { w }
}

/// `name` as a variable's name that pgmpy's reader takes in a `probability ( … )` line:
/// Unicode letters and digits, `-`, `_` and `.`; any other character becomes `_`.
fn bif_word(name: &str) -> String {
    replaced(name, |c, _| !(c.is_alphanumeric() || "-_.".contains(c)))
}

/// `name` as a state's name that BIF readers (pgmpy's, bnlearn's, ours) split no further: a
/// space or one of `{}()[],;|` becomes `_`, as does the `/` of a `//` or `/*` (a comment).
/// Published networks' states (`<5`, `>=7.5`, `Asy/Patch`) stay as they are.
fn bif_state(name: &str) -> String {
    replaced(name, |c, next| {
        c.is_whitespace()
            || "{}()[],;|".contains(c)
            || (c == '/' && matches!(next, Some('/' | '*')))
    })
}

/// `names` made distinct BIF names by `rule` (a name already taken gets `_2`, `_3`, …).
fn bif_words<'n>(names: impl Iterator<Item = &'n String>, rule: fn(&str) -> String) -> Vec<String> {
    let mut taken = std::collections::HashSet::new();
    names
        .map(|n| {
            let base = rule(n);
            let mut w = base.clone();
            let mut k = 1;
            while !taken.insert(w.clone()) {
                k += 1;
                w = format!("{base}_{k}");
            }
            w
        })
        .collect()
}

/// BIF text of a network: `table` for variables without parents, one `(states) values;` row
/// per parent configuration otherwise. Values are written in Rust's shortest round-trip form,
/// so reading the text back gives the same network to the last bit. A name that other readers
/// would not take ([`bif_word`] for variables, [`bif_state`] for states) is written with `_`
/// in their place, and a comment at the top says what it stands for.
pub fn to_bif(net: &Network) -> String {
    let vars = bif_words(net.vars.iter().map(|v| &v.name), bif_word);
    let states: Vec<Vec<String>> = net
        .vars
        .iter()
        .map(|v| bif_words(v.states.iter(), bif_state))
        .collect();
    let mut s = String::new();
    for (v, var) in net.vars.iter().enumerate() {
        if vars[v] != var.name {
            s += &format!("// variable {} is {:?}\n", vars[v], var.name);
        }
        for (w, name) in states[v].iter().zip(&var.states) {
            if w != name {
                s += &format!("// state {} of {} is {:?}\n", w, vars[v], name);
            }
        }
    }
    s += &format!("network {} {{\n}}\n", bif_word(&net.name));
    for (v, var) in net.vars.iter().enumerate() {
        s += &format!(
            "variable {} {{\n  type discrete [ {} ] {{ {} }};\n}}\n",
            vars[v],
            var.card(),
            states[v].join(", ")
        );
    }
    let join = |vals: &[f64]| {
        vals.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (v, var) in net.vars.iter().enumerate() {
        let r = var.card();
        let ps = &net.parents[v];
        if ps.is_empty() {
            s += &format!(
                "probability ( {} ) {{\n  table {};\n}}\n",
                vars[v],
                join(&net.cpts[v])
            );
            continue;
        }
        let names: Vec<&str> = ps.iter().map(|&p| vars[p].as_str()).collect();
        s += &format!("probability ( {} | {} ) {{\n", vars[v], names.join(", "));
        let cards: Vec<usize> = ps.iter().map(|&p| net.vars[p].card()).collect();
        for j in 0..net.configs(v) {
            let mut rest = j;
            let mut row = vec![""; ps.len()];
            for i in (0..ps.len()).rev() {
                row[i] = states[ps[i]][rest % cards[i]].as_str();
                rest /= cards[i];
            }
            s += &format!(
                "  ({}) {};\n",
                row.join(", "),
                join(&net.cpts[v][j * r..(j + 1) * r])
            );
        }
        s += "}\n";
    }
    s
}

/// Writes a network as BIF, atomically.
pub fn write_bif(net: &Network, path: &Path) -> std::io::Result<()> {
    crate::fsutil::write_atomic(path, to_bif(net).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASIA_PART: &str = "network unknown {\n}\n// a comment\nvariable a { type discrete [ 2 ] { yes, no }; }\n\
        variable b { type discrete [ 3 ] { x, y, z }; property weight = 2 ; }\n\
        probability ( a ) { table 0.25, 0.75; }\n\
        probability ( b | a ) { (yes) 0.1, 0.2, 0.7; default 0.3, 0.3, 0.4; }\n";

    #[test]
    fn reads_rows_tables_defaults_and_round_trips() {
        let net = parse_bif(ASIA_PART, "t.bif").unwrap();
        assert_eq!(net.vars[1].states, vec!["x", "y", "z"]);
        assert_eq!(net.parents, vec![vec![], vec![0]]);
        assert_eq!(net.cpts[1], vec![0.1, 0.2, 0.7, 0.3, 0.3, 0.4]);
        let text = to_bif(&net);
        let back = parse_bif(&text, "t2.bif").unwrap();
        assert_eq!(back, net);
        assert_eq!(to_bif(&back), text);
    }

    /// Names other readers would refuse are written as BIF words, distinct, with a comment
    /// naming what each stands for; the values are unchanged.
    #[test]
    fn names_other_readers_refuse_are_written_as_words_and_said() {
        let mut net = parse_bif(ASIA_PART, "t.bif").unwrap();
        net.vars[0].name = "grip force (N)".into();
        net.vars[1].states = vec!["a b".into(), "a_b".into(), "".into()];
        assert_eq!(bif_state("<5 / >=7.5 // x"), "<5_/_>=7.5__/_x");
        let text = to_bif(&net);
        assert!(text.starts_with(
            "// variable grip_force__N_ is \"grip force (N)\"\n\
             // state a_b of b is \"a b\"\n// state a_b_2 of b is \"a_b\"\n// state _ of b is \"\"\n"
        ));
        let back = parse_bif(&text, "back.bif").unwrap();
        assert_eq!(back.vars[0].name, "grip_force__N_");
        assert_eq!(back.vars[1].states, vec!["a_b", "a_b_2", "_"]);
        assert_eq!((back.parents, back.cpts), (net.parents, net.cpts));
    }

    #[test]
    fn a_table_with_parents_lists_the_child_state_slowest() {
        let t = "variable a { type discrete [ 2 ] { 0, 1 }; }\nvariable b { type discrete [ 2 ] { u, v }; }\n\
            probability ( a ) { table 0.5, 0.5; }\nprobability ( b | a ) { table 0.1, 0.8, 0.9, 0.2; }\n";
        let net = parse_bif(t, "t.bif").unwrap();
        // p(b=u|a=0)=0.1, p(b=u|a=1)=0.8.
        assert_eq!(net.cpts[1], vec![0.1, 0.9, 0.8, 0.2]);
    }

    #[test]
    fn malformed_input_names_line_and_token() {
        let e = |t: &str| parse_bif(t, "n.bif").unwrap_err().to_string();
        assert_eq!(
            e("variable a { type discrete [ 2 ] { x, y } }"),
            "n.bif:1: expected ';', found '}'"
        );
        assert_eq!(
            e("variable a { type discrete [ 2 ] { x, y }; }\nprobability ( a ) { table 0.5, x; }"),
            "n.bif:2: 'x' is not a number"
        );
        assert_eq!(
            e("probability ( q ) { table 1; }"),
            "n.bif:1: unknown variable 'q'"
        );
        assert_eq!(
            e("bogus"),
            "n.bif:1: expected 'network', 'variable' or 'probability', found 'bogus'"
        );
        assert!(
            e("variable a { type discrete [ 2 ] { x, y }; }\nprobability ( a ) { table 0.5, 0.7; }")
                .contains("the table of 'a' has a row summing to 1.2")
        );
        let cyc = "variable a { type discrete [ 2 ] { x, y }; }\nvariable b { type discrete [ 2 ] { x, y }; }\n\
            probability ( a | b ) { table 0.5, 0.5, 0.5, 0.5; }\nprobability ( b | a ) { table 0.5, 0.5, 0.5, 0.5; }";
        assert!(
            e(cyc).contains("the graph has a cycle through"),
            "{}",
            e(cyc)
        );
        assert!(
            e("variable a { type discrete [ 2 ] { x, y }; }")
                .contains("'a' has no probability block")
        );
        assert_eq!(
            e("variable a { type discrete [ 2 ] { x, y"),
            "n.bif:1: unexpected end of file, expected '}'"
        );
    }
}
