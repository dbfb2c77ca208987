//! The documentation's links: every relative link and image in README.md, the top-level
//! records and docs/ names a file that exists, and an anchor names a heading of its page
//! (GitHub's slugs), so a page moved or a heading renamed breaks a test, not a reader's click;
//! its examples load, its flags exist, and every figure it quotes is the current one.

use std::path::{Path, PathBuf};

/// The pages checked: the front page, the records beside it, and every page of docs/.
fn pages() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut pages: Vec<PathBuf> = ["README.md", "BENCHMARKS.md", "RELIABILITY.md"]
        .iter()
        .map(|p| root.join(p))
        .collect();
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    pages.extend(docs);
    pages
}

/// The link targets of a Markdown text (`[text](target)` and `![alt](target)`), outside fenced
/// code blocks and inline code, with the line each is on.
fn links(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Inline code spans hold example syntax, not links.
        let prose: String = line
            .split('`')
            .enumerate()
            .filter(|(k, _)| k % 2 == 0)
            .map(|(_, s)| s)
            .collect::<Vec<_>>()
            .join(" ");
        let mut rest = prose.as_str();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            out.push((i + 1, after[..end].trim().to_string()));
            rest = &after[end..];
        }
    }
    out
}

/// GitHub's anchor of a heading: lower case, punctuation dropped (letters, digits, `-` and `_`
/// kept), spaces as hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a page's headings (outside fenced code).
fn anchors(text: &str) -> Vec<String> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.push(slug(line.trim_start_matches('#')));
        }
    }
    out
}

/// The broken links of one page: `file:line: target (why)`.
fn broken(page: &Path, text: &str) -> Vec<String> {
    let dir = page.parent().expect("a page is in a directory");
    let mut out = Vec::new();
    for (line, target) in links(text) {
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (path, anchor) = match target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (target.as_str(), None),
        };
        let file = if path.is_empty() {
            page.to_path_buf()
        } else {
            dir.join(path)
        };
        let why = if !file.exists() {
            Some("no such file".to_string())
        } else if let Some(a) = anchor {
            // The page's own headings are the text given, the same as on disk once saved.
            let body = if path.is_empty() {
                text.to_string()
            } else {
                std::fs::read_to_string(&file).unwrap_or_default()
            };
            (!anchors(&body).iter().any(|h| h == a)).then(|| format!("no heading #{a}"))
        } else {
            None
        };
        if let Some(why) = why {
            out.push(format!("{}:{line}: {target} ({why})", page.display()));
        }
    }
    out
}

#[test]
fn every_relative_link_of_the_documentation_resolves() {
    let pages = pages();
    assert!(pages.len() >= 8, "README, the records and docs/: {pages:?}");
    let mut bad = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).expect("a readable page");
        checked += links(&text).len();
        bad.extend(broken(page, &text));
    }
    assert!(
        checked > 20,
        "only {checked} links found: the parser lost them"
    );
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}

#[test]
fn the_link_check_finds_a_missing_file_and_a_missing_heading() {
    let page = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    let text = "# Top heading, with punctuation!\n\
                [fine](#top-heading-with-punctuation) [gone](docs/nowhere.md)\n\
                ![pic](screenshots/app_latent.png) [web](https://example.org/x)\n\
                `[code](nowhere.md)`\n```\n[fenced](nowhere.md)\n```\n\
                [anchor](docs/method.md#no-such-heading)\n";
    let bad = broken(&page, text);
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(
        bad[0].ends_with("docs/nowhere.md (no such file)"),
        "{bad:?}"
    );
    assert!(bad[1].contains("(no heading #no-such-heading)"), "{bad:?}");
}

#[test]
fn the_readme_is_a_front_page() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))
        .expect("README.md");
    let lines = text.lines().count();
    assert!(
        lines <= 200,
        "README.md has {lines} lines; the rest belongs in docs/"
    );
}

/// The fenced blocks of language `lang` of a Markdown text, with the line each starts on.
fn blocks(text: &str, lang: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut open: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let fence = line.trim_start().strip_prefix("```");
        match (&mut open, fence) {
            (None, Some(l)) if l.trim() == lang => open = Some((i + 1, String::new())),
            (Some(_), Some(_)) => out.extend(open.take()),
            (Some((_, body)), None) => {
                body.push_str(line);
                body.push('\n');
            }
            _ => {}
        }
    }
    out
}

/// Every `streams.json` example of the documentation (a JSON block of format
/// `latentbn-streams`) loads as written, over a CSV of twenty rows with the columns it
/// declares; and every TOML block is a configuration the library reads. An example a
/// newcomer copies is then one that works.
#[test]
fn every_dataset_and_configuration_example_of_the_documentation_loads() {
    let mut datasets = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let name = page.file_name().unwrap().to_string_lossy().into_owned();
        for (line, body) in blocks(&text, "json") {
            if !body.contains("latentbn-streams") {
                continue;
            }
            let at = format!("{name}:{line}");
            let manifest: serde_json::Value =
                serde_json::from_str(&body).unwrap_or_else(|e| panic!("{at}: not JSON: {e}"));
            let dir = crate::common::scratch_dir("doc-example");
            std::fs::write(dir.join("streams.json"), &body).unwrap();
            let mut header = Vec::new();
            let mut cells: Vec<Box<dyn Fn(usize) -> String>> = Vec::new();
            for (k, s) in manifest["streams"].as_array().unwrap().iter().enumerate() {
                let states: Vec<String> = s["states"]
                    .as_array()
                    .map(|a| a.iter().map(|v| v.as_str().unwrap().to_string()).collect())
                    .unwrap_or_default();
                for (j, c) in s["columns"].as_array().unwrap().iter().enumerate() {
                    header.push(c.as_str().unwrap().to_string());
                    let states = states.clone();
                    cells.push(if s["kind"] == "discrete" {
                        Box::new(move |i| states[i % states.len()].clone())
                    } else {
                        Box::new(move |i| format!("{}", ((i * 7 + j * 3 + k) as f64 * 0.37).sin()))
                    });
                }
            }
            let mut csv = header.join(",") + "\n";
            for i in 0..20 {
                let row: Vec<String> = cells.iter().map(|f| f(i)).collect();
                csv += &(row.join(",") + "\n");
            }
            std::fs::write(dir.join(manifest["csv"].as_str().unwrap()), csv).unwrap();
            let data = latentbn::dataset::Dataset::load(&dir)
                .unwrap_or_else(|e| panic!("{at}: the example does not load: {e}"));
            assert_eq!(data.rows, 20, "{at}");
            datasets += 1;
        }
        for (line, body) in blocks(&text, "toml") {
            toml::from_str::<latentbn::pipeline::PipelineConfig>(&body)
                .unwrap_or_else(|e| panic!("{name}:{line}: not a configuration: {e}"));
        }
    }
    assert!(
        datasets > 0,
        "the README's streams.json example was not found"
    );
}

/// The subcommands a `--help` text lists (its `Commands:` section, less `help`).
fn subcommands(help: &str) -> Vec<String> {
    help.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect()
}

/// Every flag that a command's `--help` shows, of every command and subcommand, is in
/// docs/cli.md (as `--flag`): a flag nobody documented fails here.
#[test]
fn every_flag_of_the_command_line_is_in_cli_md() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cli = std::fs::read_to_string(root.join("docs/cli.md")).unwrap();
    let documented = |flag: &str| {
        cli.match_indices(flag).any(|(i, _)| {
            let next = cli[i + flag.len()..].chars().next();
            next.is_none_or(|c| !(c.is_ascii_alphanumeric() || c == '-'))
        })
    };
    let help = |path: &[String]| {
        let out = crate::common::bin()
            .args(path)
            .arg("--help")
            .output()
            .unwrap();
        assert!(out.status.success(), "{path:?} --help failed");
        String::from_utf8(out.stdout).unwrap()
    };
    let mut todo: Vec<Vec<String>> = subcommands(&help(&[]))
        .into_iter()
        .map(|c| vec![c])
        .collect();
    let (mut missing, mut seen) = (Vec::new(), 0);
    while let Some(path) = todo.pop() {
        let text = help(&path);
        let subs = subcommands(&text);
        todo.extend(subs.into_iter().map(|s| {
            let mut p = path.clone();
            p.push(s);
            p
        }));
        for line in text.lines().skip_while(|l| !l.starts_with("Options:")) {
            let Some(flag) = line
                .split_whitespace()
                .find(|w| w.starts_with("--"))
                .map(|w| {
                    w.trim_end_matches(',')
                        .split('=')
                        .next()
                        .unwrap()
                        .to_string()
                })
            else {
                continue;
            };
            if flag == "--help" || flag == "--version" {
                continue;
            }
            seen += 1;
            if !documented(&flag) {
                missing.push(format!("{} {flag}", path.join(" ")));
            }
        }
    }
    assert!(seen > 40, "only {seen} flags found");
    assert!(missing.is_empty(), "not in docs/cli.md: {missing:?}");
}

/// The dataset directory under examples/, written by pandas as docs/data-format.md's recipe
/// does (examples/make_sensors.py): its index column left out and said so, its quoted state
/// holding a comma read whole, its empty cells missing, its split drawn.
#[test]
fn the_examples_dataset_written_by_pandas_loads() {
    use latentbn::dataset::{Dataset, MISSING, StreamValues};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/sensors");
    let d = Dataset::load(&dir).unwrap();
    assert!(
        d.index_column,
        "pandas' index column is said to be left out"
    );
    assert_eq!(d.rows, 240);
    assert_eq!(d.manifest.split.test.len(), 72);
    let grip = d
        .manifest
        .streams
        .iter()
        .position(|s| s.name == "grip")
        .unwrap();
    assert_eq!(
        d.manifest.streams[grip].states,
        vec!["pinch, precision", "power"]
    );
    let StreamValues::Discrete(g) = &d.values[grip] else {
        panic!("grip is discrete")
    };
    assert!(g.iter().all(|&k| k != MISSING && k < 2));
    assert!(g.contains(&0) && g.contains(&1));
    let StreamValues::Continuous(force) = &d.values[0] else {
        panic!("force is continuous")
    };
    // Every 17th row's f2 was NaN in pandas: an empty cell, missing here.
    let missing = force.chunks(3).filter(|r| r[1].is_nan()).count();
    assert_eq!(missing, 240usize.div_ceil(17));
}

/// The `<!-- fact:ID -->VALUE<!-- /fact -->` spans of a text: (line, id, value).
fn fact_spans(text: &str) -> Vec<(usize, String, String)> {
    const OPEN: &str = "<!-- fact:";
    const CLOSE: &str = "<!-- /fact -->";
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(a) = rest.find(OPEN) {
        let line = text[..text.len() - rest.len() + a].lines().count().max(1);
        let after = &rest[a + OPEN.len()..];
        let (id, tail) = after
            .split_once(" -->")
            .expect("a fact span's opening ends in -->");
        let (value, tail) = tail.split_once(CLOSE).expect("a fact span is closed");
        out.push((line, id.to_string(), value.to_string()));
        rest = tail;
    }
    out
}

/// One number per fact: every page that quotes a measured figure quotes bench/current.json's
/// (the spans `python3 bench/current.py` rewrites), and BENCHMARKS.md's current-figures table
/// holds every fact's value.
#[test]
fn every_quoted_figure_is_the_current_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("bench/current.json")).expect("bench/current.json"),
    )
    .expect("bench/current.json is JSON");
    let facts: std::collections::BTreeMap<String, String> = json["facts"]
        .as_array()
        .expect("a list of facts")
        .iter()
        .map(|f| {
            let s = |k: &str| {
                f[k].as_str()
                    .unwrap_or_else(|| panic!("{k} of {f}"))
                    .to_string()
            };
            (s("id"), s("value"))
        })
        .collect();
    let mut bad = Vec::new();
    let mut quoted = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).expect("a page");
        for (line, id, value) in fact_spans(&text) {
            quoted += 1;
            match facts.get(&id) {
                None => bad.push(format!("{}:{line}: no fact '{id}'", page.display())),
                Some(v) if *v != value => bad.push(format!(
                    "{}:{line}: '{id}' quoted as '{value}', current '{v}'",
                    page.display()
                )),
                Some(_) => {}
            }
        }
    }
    let bench = std::fs::read_to_string(root.join("BENCHMARKS.md")).expect("BENCHMARKS.md");
    let table = bench
        .split_once("<!-- current:begin -->")
        .and_then(|(_, t)| t.split_once("<!-- current:end -->"))
        .map(|(t, _)| t)
        .expect("BENCHMARKS.md's current-figures block");
    for (id, v) in &facts {
        if !table.contains(&format!("**{v}**")) {
            bad.push(format!("BENCHMARKS.md's current table lacks '{id}' ({v})"));
        }
    }
    assert!(quoted >= 8, "only {quoted} quoted figures found");
    assert!(bad.is_empty(), "run python3 bench/current.py: {bad:?}");
}

#[test]
fn a_fact_span_is_read_with_its_line() {
    let spans =
        fact_spans("a\nb <!-- fact:x -->1 s<!-- /fact --> c <!-- fact:y -->2<!-- /fact -->");
    assert_eq!(
        spans,
        vec![
            (2, "x".to_string(), "1 s".to_string()),
            (2, "y".to_string(), "2".to_string())
        ]
    );
}
