//! Every `docs/SPEC.md §n` that the code, the harness's help and reports, the scripts and the
//! docs cite is a section of docs/SPEC.md, and nothing cites a specification outside the
//! repository.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The section numbers of docs/SPEC.md's headings (`## §4 ...`, `### §4.4 ...`).
fn sections() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("docs/SPEC.md")).unwrap();
    text.lines()
        .filter(|l| l.starts_with('#'))
        .filter_map(|l| l.split('§').nth(1))
        .filter_map(|rest| rest.split_whitespace().next())
        .map(str::to_owned)
        .collect()
}

/// The sections `text` cites as `docs/SPEC.md §n`, and any bare `SPEC §n` (a citation that does
/// not say where the specification is).
fn citations(text: &str) -> (Vec<String>, usize) {
    let cited = text
        .split("docs/SPEC.md §")
        .skip(1)
        .map(|rest| {
            let n: String = rest
                .chars()
                .take_while(|c| c.is_ascii_digit() || *c == '.')
                .collect();
            n.trim_end_matches('.').to_owned()
        })
        // `§n` as a placeholder in prose is no citation.
        .filter(|n: &String| !n.is_empty())
        .collect();
    let bare = text.matches("SPEC §").count();
    (cited, bare)
}

fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if p.is_dir() {
            if ![
                ".git",
                "target",
                "corpus",
                "artifacts",
                ".venv",
                "results",
                "__pycache__",
            ]
            .contains(&name.as_str())
            {
                text_files(&p, out);
            }
        } else if ["rs", "md", "toml", "py", "sh"]
            .iter()
            .any(|e| name.ends_with(&format!(".{e}")))
            || p.parent().is_some_and(|d| d.ends_with("scripts"))
        {
            out.push(p);
        }
    }
}

#[test]
fn every_cited_section_exists() {
    let have = sections();
    for s in ["1", "2", "2.5", "3", "4", "4.4", "5", "5.2"] {
        assert!(have.iter().any(|h| h == s), "§{s} in {have:?}");
    }
    let mut files = Vec::new();
    text_files(&root(), &mut files);
    assert!(files.len() > 50, "{}", files.len());
    let (mut missing, mut bare, mut outside, mut total) = (Vec::new(), Vec::new(), Vec::new(), 0);
    for f in &files {
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        let rel = f.strip_prefix(root()).unwrap_or(f).display().to_string();
        if rel.ends_with("spec_citations.rs") {
            // Its negative control cites a missing section on purpose.
            continue;
        }
        let (cited, b) = citations(&text);
        total += cited.len();
        for c in cited {
            if !have.contains(&c) {
                missing.push(format!("{rel}: §{c}"));
            }
        }
        if b > 0 {
            bare.push(rel.clone());
        }
        if text.contains(&["shared", "SPEC.md"].join("/")) {
            outside.push(rel);
        }
    }
    assert!(total > 100, "citations found: {total}");
    assert!(
        missing.is_empty(),
        "cited sections missing from docs/SPEC.md: {missing:?}"
    );
    assert!(bare.is_empty(), "`SPEC §n` without docs/SPEC.md: {bare:?}");
    assert!(
        outside.is_empty(),
        "a specification outside the repository: {outside:?}"
    );
}

#[test]
fn a_citation_of_a_missing_section_is_caught() {
    // The negative control of the scan above.
    let have = sections();
    let (cited, bare) = citations("see docs/SPEC.md §9.7, and SPEC §2.");
    assert_eq!(cited, ["9.7"]);
    assert_eq!(bare, 1);
    assert!(!have.contains(&cited[0]));
    let (cited, _) = citations("(docs/SPEC.md §4.4).");
    assert_eq!(cited, ["4.4"]);
}
