//! The house's shape, checked on the source: every file under `src/` is parsed with `syn` and
//!
//! - no function (free, method, trait default, nested, test) is longer than
//!   [`MAX_FUNCTION_LINES`] lines, from its first attribute-free line to its closing brace;
//! - no file is longer than [`MAX_FILE_LINES`] lines unless its module doc says why, in a
//!   sentence containing "over 900 lines";
//! - no module imports from a layer above its own ([`LAYERS`]; the README's Layout section).
//!
//! A failure lists every offender with its file and line, so the list is the to-do.

mod common;

use std::path::{Path, PathBuf};

use syn::spanned::Spanned;
use syn::visit::Visit;

/// Longest function allowed, in lines.
const MAX_FUNCTION_LINES: usize = 120;
/// Longest file allowed without a module doc saying why, in lines.
const MAX_FILE_LINES: usize = 900;
/// What a long file's module doc must say (in a sentence explaining why it is long).
const LONG_FILE_MARK: &str = "over 900 lines";

/// The layers, bottom first: a module may import its own layer and the ones below it. The first
/// path segment under `src/` names the module (`src/bake/clip.rs` is `bake`, `src/run.rs` is
/// `run`); `main.rs` is the top.
const LAYERS: &[(&str, u32)] = &[
    ("math", 0),
    ("progress", 0),
    ("geom", 1),
    ("surface", 2),
    ("scene", 3),
    ("bake", 4),
    ("export", 5),
    ("run", 6),
    ("render", 7),
    ("sweep", 7),
    ("batch", 7),
    ("lib", 8),
    ("main", 8),
    ("cli", 8),
];

fn layer_of(module: &str) -> Option<u32> {
    LAYERS.iter().find(|(m, _)| *m == module).map(|&(_, l)| l)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module a file belongs to: the first component under `src/`, without `.rs`.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_str()
        .unwrap();
    first.trim_end_matches(".rs").to_string()
}

struct Finder<'a> {
    file: &'a str,
    module: String,
    long_functions: Vec<String>,
    upward_imports: Vec<String>,
}

impl Finder<'_> {
    fn check_length(&mut self, name: &str, body: &syn::Block, sig: &syn::Signature) {
        let start = sig.span().start().line;
        let end = body.span().end().line;
        let lines = end + 1 - start;
        if lines > MAX_FUNCTION_LINES {
            self.long_functions
                .push(format!("{}:{start}: fn {name} is {lines} lines", self.file));
        }
    }
}

impl<'ast> Visit<'ast> for Finder<'_> {
    fn visit_item_fn(&mut self, f: &'ast syn::ItemFn) {
        self.check_length(&f.sig.ident.to_string(), &f.block, &f.sig);
        syn::visit::visit_item_fn(self, f);
    }
    fn visit_impl_item_fn(&mut self, f: &'ast syn::ImplItemFn) {
        self.check_length(&f.sig.ident.to_string(), &f.block, &f.sig);
        syn::visit::visit_impl_item_fn(self, f);
    }
    fn visit_trait_item_fn(&mut self, f: &'ast syn::TraitItemFn) {
        if let Some(body) = &f.default {
            self.check_length(&f.sig.ident.to_string(), body, &f.sig);
        }
        syn::visit::visit_trait_item_fn(self, f);
    }
    fn visit_path(&mut self, p: &'ast syn::Path) {
        let mut segs = p.segments.iter();
        if let (Some(first), Some(second)) = (segs.next(), segs.next()) {
            if first.ident == "crate" {
                self.check_import(&second.ident.to_string(), p.span().start().line);
            }
        }
        syn::visit::visit_path(self, p);
    }
    fn visit_use_tree(&mut self, tree: &'ast syn::UseTree) {
        if let syn::UseTree::Path(p) = tree {
            if p.ident == "crate" {
                let line = p.ident.span().start().line;
                for target in use_targets(&p.tree) {
                    self.check_import(&target, line);
                }
                return;
            }
        }
        syn::visit::visit_use_tree(self, tree);
    }
}

/// The first segments under `crate::` that a use tree names (`crate::{a::X, b}` names a and b).
fn use_targets(tree: &syn::UseTree) -> Vec<String> {
    match tree {
        syn::UseTree::Path(p) => vec![p.ident.to_string()],
        syn::UseTree::Name(n) => vec![n.ident.to_string()],
        syn::UseTree::Rename(r) => vec![r.ident.to_string()],
        syn::UseTree::Group(g) => g.items.iter().flat_map(use_targets).collect(),
        syn::UseTree::Glob(_) => vec![],
    }
}

impl Finder<'_> {
    fn check_import(&mut self, target: &str, line: usize) {
        let (Some(own), Some(theirs)) = (layer_of(&self.module), layer_of(target)) else {
            return;
        };
        if theirs > own {
            self.upward_imports.push(format!(
                "{}:{line}: {} (layer {own}) imports crate::{target} (layer {theirs})",
                self.file, self.module
            ));
        }
    }
}

#[test]
fn functions_files_and_layers_keep_the_house_rules() {
    let root = common::repo_root();
    let src = root.join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    assert!(files.len() > 20, "expected the sources, found {files:?}");

    let mut problems = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let rel = path.strip_prefix(&root).unwrap().display().to_string();
        let module = module_of(&src, path);
        if layer_of(&module).is_none() {
            problems.push(format!(
                "{rel}: module `{module}` has no layer in tests/house_rules.rs LAYERS"
            ));
        }
        let ast = syn::parse_file(&text).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let lines = text.lines().count();
        if lines > MAX_FILE_LINES {
            let doc: String = text
                .lines()
                .take_while(|l| l.starts_with("//!") || l.trim().is_empty())
                .collect::<Vec<_>>()
                .join(" ")
                .replace("//!", " ");
            let doc = doc.split_whitespace().collect::<Vec<_>>().join(" ");
            if !doc.contains(LONG_FILE_MARK) {
                problems.push(format!(
                    "{rel}: {lines} lines (> {MAX_FILE_LINES}) and its module doc does not say \
                     why (\"{LONG_FILE_MARK}\")"
                ));
            }
        }
        let mut finder = Finder {
            file: &rel,
            module,
            long_functions: Vec::new(),
            upward_imports: Vec::new(),
        };
        finder.visit_file(&ast);
        problems.extend(finder.long_functions);
        problems.extend(finder.upward_imports);
    }
    assert!(
        problems.is_empty(),
        "{} house-rule problems:\n  {}",
        problems.len(),
        problems.join("\n  ")
    );
}
