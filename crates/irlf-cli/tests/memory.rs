//! What a hostile input may cost: compression bombs and lying sizes are
//! refused with the peak resident memory of the `irlf` process that reads
//! them measured (`wait4`'s `ru_maxrss` of the child, run from a small
//! helper process), a header length of
//! 4 GiB is refused under a 2 GiB address-space limit (exit 2, never an
//! abort), a header one byte over the limit is refused, and JSON lists
//! too long for the address space are refused the same way. A fit's
//! feature-sized vectors stay within the estimate its memory budget is
//! checked against, and a declared feature count beyond that budget is
//! refused before it is allocated.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use irlf_cli::write::Out;

mod common;
use common::patch_size;

/// What a refusal may cost: a fixed few tens of MB (the binary, its
/// allocator, one decoding buffer), far below the 1 GiB the bombs inflate to.
const REFUSAL_BUDGET: u64 = 100 << 20;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("irlf-mem-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Set in a helper process: the program and arguments to run and
/// measure, separated by the unit separator `\x1f`.
const HELPER_CMD: &str = "IRLF_MEMORY_HELPER_CMD";
/// Set in a helper process: where it writes the exit code, the peak and
/// the child's stderr.
const HELPER_OUT: &str = "IRLF_MEMORY_HELPER_OUT";

/// Runs `args` and returns its exit code (128 + signal if killed), its
/// stderr and its peak resident memory in bytes.
///
/// Linux counts into a process's `ru_maxrss` the peak of the address space
/// it replaced at `exec`, which for a child spawned from this test process
/// is this process's own peak (bundles built in memory, other tests). So
/// the command is run by a helper (this test binary re-executed, running
/// only [`measure_helper`]), whose fresh address space is a few MB.
fn run_measured(args: &[&str]) -> (i32, String, u64) {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let out = std::env::temp_dir().join(format!(
        "irlf-mem-{}-{}.out",
        std::process::id(),
        N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let status = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "measure_helper",
            "--ignored",
            "--test-threads=1",
            "-q",
        ])
        .env(HELPER_CMD, args.join("\x1f"))
        .env(HELPER_OUT, &out)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "the measuring helper failed: {status}");
    let text = std::fs::read_to_string(&out).unwrap();
    std::fs::remove_file(&out).unwrap();
    let (head, err) = text.split_once('\n').unwrap();
    let (code, peak) = head.split_once(' ').unwrap();
    (
        code.parse().unwrap(),
        err.to_string(),
        peak.parse().unwrap(),
    )
}

/// Not a test: the helper [`run_measured`] starts, which runs the command
/// in its environment, reaps it with `wait4` and writes `CODE PEAK\n` and
/// the command's stderr to the file its environment names.
#[test]
#[ignore = "a helper process for run_measured, not a test of its own"]
#[allow(unsafe_code, clippy::zombie_processes)]
fn measure_helper() {
    let (Ok(cmd), Ok(out)) = (std::env::var(HELPER_CMD), std::env::var(HELPER_OUT)) else {
        return;
    };
    let args: Vec<&str> = cmd.split('\x1f').collect();
    let mut child = Command::new(args[0])
        .args(&args[1..])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: `rusage` is a plain C struct for which all zero bytes is a
    // valid value; `pid` is this process's own child, not yet waited for
    // (std waits only in `wait`/`try_wait`, never called on it), and both
    // pointers are to live locals valid for writes.
    let (r, ru) = unsafe {
        let mut ru: libc::rusage = std::mem::zeroed();
        (libc::wait4(pid, &mut status, 0, &mut ru), ru)
    };
    assert_eq!(r, pid, "wait4: {}", std::io::Error::last_os_error());
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        128 + libc::WTERMSIG(status)
    };
    // Linux reports ru_maxrss in KiB.
    let peak = ru.ru_maxrss as u64 * 1024;
    std::fs::write(out, format!("{code} {peak}\n{err}")).unwrap();
}

fn irlf_inspect(path: &Path) -> (i32, String, u64) {
    run_measured(&[
        env!("CARGO_BIN_EXE_irlf"),
        "inspect",
        path.to_str().unwrap(),
    ])
}

/// The valid 2-state bundle's arrays but `transition_data`, as `.npy` bytes.
fn other_entries() -> Vec<(String, Vec<u8>)> {
    [
        Out::i64s("n_states", &[], &[2]),
        Out::i64s("n_actions", &[], &[2]),
        Out::i64s("transition_indptr", &[5], &[0, 1, 3, 4, 6]),
        Out::i32s("transition_indices", &[6], &[0, 0, 1, 1, 0, 1]),
        Out::f64s("features", &[2, 1], &[0.0, 1.0]),
    ]
    .iter()
    .map(|o| (o.name().to_string(), o.npy()))
    .collect()
}

/// A `.npy` header (version 1.0) for float64 of `shape`.
fn f64_header(shape: &str) -> Vec<u8> {
    let dict = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}\n");
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    v.extend_from_slice(dict.as_bytes());
    v
}

/// A bundle whose `transition_data` entry is `header` followed by `zeros`
/// zero bytes, compressed with `method` (streamed: the zeros are never
/// held in memory).
fn bomb(
    path: &Path,
    method: zip::CompressionMethod,
    header: &[u8],
    values: &[u8],
    zeros: u64,
) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::FileOptions::default()
        .compression_method(method)
        .large_file(true);
    for (name, bytes) in other_entries() {
        zip.start_file(format!("{name}.npy"), options).unwrap();
        zip.write_all(&bytes).unwrap();
    }
    zip.start_file("transition_data.npy", options).unwrap();
    zip.write_all(header).unwrap();
    zip.write_all(values).unwrap();
    let block = vec![0u8; 1 << 20];
    let mut left = zeros;
    while left > 0 {
        let n = left.min(block.len() as u64) as usize;
        zip.write_all(&block[..n]).unwrap();
        left -= n as u64;
    }
    let bytes = zip.finish().unwrap().into_inner();
    std::fs::write(path, &bytes).unwrap();
    bytes
}

const GIB: u64 = 1 << 30;

#[test]
fn compression_bombs_are_refused_from_their_headers_within_the_budget() {
    let d = dir("bombs");
    // transition_data honestly declares 2^27 float64 (1 GiB) beside 6
    // transition_indices: refused when the headers are compared.
    let header = f64_header("(134217728,)");
    let deflate = d.join("deflate.npz");
    let bytes = bomb(
        &deflate,
        zip::CompressionMethod::Deflated,
        &header,
        &[],
        GIB,
    );
    assert!(bytes.len() < 2 << 20, "{} bytes", bytes.len());
    // The same entry lying about its size in the zip headers (4 KiB).
    let mut lying = bytes;
    assert!(patch_size(&mut lying, GIB + header.len() as u64, 4096) >= 2);
    let liar = d.join("lying.npz");
    std::fs::write(&liar, &lying).unwrap();
    // bzip2 packs the gibibyte into a few hundred bytes.
    let bzip2 = d.join("bzip2.npz");
    let bytes = bomb(&bzip2, zip::CompressionMethod::Bzip2, &header, &[], GIB);
    assert!(bytes.len() < 64 << 10, "{} bytes", bytes.len());

    for path in [&deflate, &liar, &bzip2] {
        let (code, err, peak) = irlf_inspect(path);
        assert_eq!(code, 2, "{}: {err}", path.display());
        assert!(
            err.contains("transition_indices (6,) and transition_data (134217728,) must be 1-D of the same length"),
            "{}: {err}",
            path.display()
        );
        assert!(
            peak < REFUSAL_BUDGET,
            "{}: peak resident {peak} bytes",
            path.display()
        );
    }
}

#[test]
fn an_entry_inflating_past_its_declared_array_is_refused_at_that_size() {
    let d = dir("trailing");
    // A consistent header, (6,), and the six values, then a gibibyte more;
    // the zip headers lie (4 KiB) or not.
    let header = f64_header("(6,)");
    let values: Vec<u8> = [1.0f64, 0.2, 0.8, 1.0, 0.5, 0.5]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let honest = d.join("honest.npz");
    let bytes = bomb(
        &honest,
        zip::CompressionMethod::Deflated,
        &header,
        &values,
        GIB,
    );
    let mut lying = bytes;
    let size = GIB + (header.len() + values.len()) as u64;
    assert!(patch_size(&mut lying, size, 4096) >= 2);
    let liar = d.join("lying.npz");
    std::fs::write(&liar, &lying).unwrap();
    for path in [&honest, &liar] {
        let (code, err, peak) = irlf_inspect(path);
        assert_eq!(code, 2, "{}: {err}", path.display());
        assert!(
            err.contains(
                "array `transition_data`: its entry holds more than the 48 bytes its shape (6,) declares"
            ),
            "{}: {err}",
            path.display()
        );
        assert!(
            peak < REFUSAL_BUDGET,
            "{}: peak resident {peak} bytes",
            path.display()
        );
    }
    // Without the extra bytes the same bundle loads.
    let ok = d.join("ok.npz");
    bomb(&ok, zip::CompressionMethod::Deflated, &header, &values, 0);
    let (code, err, _) = irlf_inspect(&ok);
    assert_eq!(code, 0, "{err}");
}

/// The valid bundle with `transition_data`'s entry replaced by `npy`
/// (stored, so the bytes are exactly these).
fn with_data_entry(path: &Path, npy: &[u8]) {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options =
        zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in other_entries() {
        zip.start_file(format!("{name}.npy"), options).unwrap();
        zip.write_all(&bytes).unwrap();
    }
    zip.start_file("transition_data.npy", options).unwrap();
    zip.write_all(npy).unwrap();
    std::fs::write(path, zip.finish().unwrap().into_inner()).unwrap();
}

#[test]
fn a_four_gib_header_length_is_exit_2_under_a_two_gib_address_space() {
    let d = dir("header-length");
    // Version 2.0: a 4-byte header length, here 4294967280.
    let mut npy = b"\x93NUMPY\x02\x00".to_vec();
    npy.extend_from_slice(&4_294_967_280u32.to_le_bytes());
    npy.extend_from_slice(b"{'descr': '<f8', 'fortran_order': False, 'shape': (6,), }");
    let path = d.join("huge-header.npz");
    with_data_entry(&path, &npy);
    let script = format!(
        "ulimit -v 2097152 && exec '{}' inspect '{}'",
        env!("CARGO_BIN_EXE_irlf"),
        path.display()
    );
    let (code, err, peak) = run_measured(&["sh", "-c", &script]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(
            "the .npy header declares 4294967280 bytes; headers over 65536 bytes are refused"
        ),
        "{err}"
    );
    assert!(peak < REFUSAL_BUDGET, "peak resident {peak} bytes");
}

#[test]
fn a_header_one_byte_over_64_kib_is_refused_and_64_kib_is_read() {
    let d = dir("header-limit");
    let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (6,), }";
    let values: Vec<u8> = [1.0f64, 0.2, 0.8, 1.0, 0.5, 0.5]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    for (len, ok) in [(64 << 10, true), ((64 << 10) + 1, false)] {
        let mut npy = b"\x93NUMPY\x02\x00".to_vec();
        npy.extend_from_slice(&(len as u32).to_le_bytes());
        npy.extend_from_slice(dict.as_bytes());
        npy.resize(12 + dict.len() + (len - dict.len() - 1), b' ');
        npy.push(b'\n');
        npy.extend_from_slice(&values);
        let path = d.join(format!("h{len}.npz"));
        with_data_entry(&path, &npy);
        let (code, err, _) = irlf_inspect(&path);
        if ok {
            assert_eq!(code, 0, "{len}: {err}");
        } else {
            assert_eq!(code, 2, "{len}: {err}");
            assert!(
                err.contains(
                    "the .npy header declares 65537 bytes; headers over 65536 bytes are refused"
                ),
                "{err}"
            );
        }
    }
}

#[test]
fn accepting_a_valid_bundle_costs_at_most_twice_its_arrays() {
    let d = dir("valid");
    // 100,000 states, 9 actions, 4 successors, 1,401 sparse features: 61 MB.
    let mdp = mdp_core::SyntheticMdp {
        n_states: 100_000,
        ..mdp_core::SyntheticMdp::paper_scale(3)
    }
    .build()
    .unwrap();
    let path = d.join("m.npz");
    let file = std::fs::File::create(&path).unwrap();
    irlf_cli::write::write_npz(
        std::io::BufWriter::new(file),
        &irlf_cli::bundle::bundle_arrays(&mdp),
    )
    .unwrap();
    drop(mdp);
    let arrays = std::fs::metadata(&path).unwrap().len();
    let (code, err, peak) = irlf_inspect(&path);
    assert_eq!(code, 0, "{err}");
    // The fixed part: the same binary refusing a tiny input.
    let tiny = d.join("tiny.npz");
    std::fs::write(&tiny, b"not a zip").unwrap();
    let (_, _, fixed) = irlf_inspect(&tiny);
    assert!(
        peak <= 2 * arrays + fixed,
        "peak {peak} bytes for {arrays} bytes of arrays (fixed part {fixed})"
    );
}

/// Writes `[` `head`, then `n` times `,0`, then `tail` to `path`, streamed.
fn long_list(path: &Path, head: &str, n: usize, tail: &str) {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    w.write_all(head.as_bytes()).unwrap();
    let block = ",0".repeat(1 << 16);
    for _ in 0..n >> 16 {
        w.write_all(block.as_bytes()).unwrap();
    }
    w.write_all(tail.as_bytes()).unwrap();
    w.flush().unwrap();
}

#[test]
fn json_lists_too_long_for_the_address_space_are_exit_2_not_an_abort() {
    let d = dir("json-lists");
    let bundle = d.join("b.npz");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&bundle).unwrap());
    let options = zip::write::FileOptions::default();
    for (name, bytes) in other_entries()
        .into_iter()
        .chain([("transition_data".to_string(), {
            Out::f64s("transition_data", &[6], &[1.0, 0.2, 0.8, 1.0, 0.5, 0.5]).npy()
        })])
    {
        zip.start_file(format!("{name}.npy"), options).unwrap();
        zip.write_all(&bytes).unwrap();
    }
    zip.finish().unwrap();
    // 2^26 + 2^16 values in 134 MB of text: growing the vector past 2^26
    // values asks for 1 GiB, which a 1 GiB address space cannot give.
    let n = (1 << 26) + (1 << 16);
    let weights = d.join("w.json");
    long_list(&weights, "[0", n, "]");
    let start = d.join("start.json");
    long_list(&start, "[0", n, "]");
    let demos = d.join("demos.jsonl");
    long_list(&demos, "{\"states\": [0", n, "], \"actions\": [0]}\n");
    let ones = d.join("one.json");
    std::fs::write(&ones, "[0.0]").unwrap();
    let irlf = env!("CARGO_BIN_EXE_irlf");
    let (b, o) = (bundle.display(), d.join("out").display().to_string());
    for (what, args) in [
        (
            "weights",
            format!(
                "plan '{b}' --weights '{}' --horizon 2 --out '{o}'",
                weights.display()
            ),
        ),
        (
            "start states",
            format!(
                "plan '{b}' --weights '{}' --start '{}' --horizon 2 --out '{o}'",
                ones.display(),
                start.display()
            ),
        ),
        (
            "demonstrations",
            format!(
                "learn '{b}' --success '{}' --horizon 2 --out '{o}'",
                demos.display()
            ),
        ),
    ] {
        let script = format!("ulimit -v 1048576 && exec '{irlf}' {args}");
        let (code, err, _) = run_measured(&["sh", "-c", &script]);
        assert_eq!(code, 2, "{what}: {err}");
        assert!(
            err.contains("cannot allocate room for more than 67108864 values"),
            "{what}: {err}"
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// The 2-state bundle with `k` declared sparse features, of which only
/// feature 0 is ever nonzero (state 1), and one demonstration `0 -> 1`.
fn sparse_feature_problem(d: &Path, k: i64) -> (PathBuf, PathBuf) {
    let mdp = d.join(format!("k{k}.npz"));
    let arrays = [
        Out::i64s("n_states", &[], &[2]),
        Out::i64s("n_actions", &[], &[2]),
        Out::i64s("transition_indptr", &[5], &[0, 1, 3, 4, 6]),
        Out::i32s("transition_indices", &[6], &[0, 0, 1, 1, 0, 1]),
        Out::f64s("transition_data", &[6], &[1.0, 0.2, 0.8, 1.0, 0.5, 0.5]),
        Out::i64s_owned("n_features", &[], vec![k]),
        Out::i64s("features_indptr", &[3], &[0, 0, 1]),
        Out::i32s("features_indices", &[1], &[0]),
        Out::f64s("features_data", &[1], &[1.0]),
    ];
    std::fs::write(&mdp, irlf_cli::write::npz_bytes(&arrays)).unwrap();
    let demos = d.join("demos.npz");
    std::fs::write(
        &demos,
        irlf_cli::write::npz_bytes(&[
            Out::i64s("states", &[1, 2], &[0, 1]),
            Out::i64s("actions", &[1, 2], &[1, 0]),
        ]),
    )
    .unwrap();
    (mdp, demos)
}

/// `irlf learn` of `mdp` from `demos` at horizon 2 for `iterations`, quiet.
fn learn_args<'a>(
    mdp: &'a Path,
    demos: &'a Path,
    out: &'a Path,
    iterations: &'a str,
) -> Vec<&'a str> {
    vec![
        env!("CARGO_BIN_EXE_irlf"),
        "learn",
        mdp.to_str().unwrap(),
        "--success",
        demos.to_str().unwrap(),
        "--horizon",
        "2",
        "--iterations",
        iterations,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]
}

#[test]
fn a_fit_holds_no_more_feature_vectors_than_its_estimate() {
    use irl_maxent::{Adam, Lbfgs, LearnConfig, Optimizer};
    let d = dir("fit-estimate");
    // 2^21 features: 16 MiB a vector, far above the binary's fixed part.
    let k = 1usize << 21;
    let (mdp, demos) = sparse_feature_problem(&d, k as i64);
    let (_, _, fixed) = irlf_inspect(&d.join("absent.npz"));
    let iterations = 6;
    let cases: [(&str, Optimizer, bool); 4] = [
        ("fixed", Optimizer::Fixed, false),
        ("adam", Optimizer::Adam(Adam::default()), false),
        ("lbfgs", Optimizer::Lbfgs(Lbfgs::default()), false),
        ("fixed", Optimizer::Fixed, true),
    ];
    for (name, optimizer, failures) in cases {
        let config = LearnConfig {
            optimizer,
            max_iterations: iterations,
            ..LearnConfig::new(2)
        };
        let estimate = config.feature_vectors_held(failures) * k as u64 * 8;
        let out = d.join("out.npz");
        let it = iterations.to_string();
        let mut args = learn_args(&mdp, &demos, &out, &it);
        args.extend(["--optimizer", name]);
        if failures {
            args.extend(["--algo", "irlf", "--failure", demos.to_str().unwrap()]);
        }
        let (code, err, peak) = run_measured(&args);
        assert_eq!(code, 0, "{name} (failures {failures}): {err}");
        assert!(
            peak <= estimate + fixed,
            "{name} (failures {failures}): peak {peak} bytes above the estimate {estimate} + {fixed}"
        );
        // Not a loose estimate either, where what is held does not depend
        // on the data (L-BFGS keeps a curvature pair only where `s . y > 0`,
        // so its estimate counts every pair it may keep).
        if name != "lbfgs" {
            assert!(
                2 * peak >= estimate,
                "{name} (failures {failures}): peak {peak} bytes, under half the estimate {estimate}"
            );
        }
    }
}

#[test]
fn a_declared_feature_count_beyond_the_memory_budget_is_refused_before_it_is_allocated() {
    let d = dir("feature-budget");
    // 2^27 features: 100 iterations would hold 106 vectors of 1 GiB.
    let (mdp, demos) = sparse_feature_problem(&d, 1 << 27);
    let out = d.join("out.npz");
    // The machine's available memory (under 100,000 GiB anywhere), then a
    // budget of 8 GiB.
    for budget in [None, Some("--max-memory=8589934592")] {
        let iterations = if budget.is_none() { "100000" } else { "100" };
        let mut args = learn_args(&mdp, &demos, &out, iterations);
        args.extend(budget);
        let (code, err, peak) = run_measured(&args);
        assert_eq!(code, 2, "{budget:?}: {err}");
        assert!(err.contains("vectors of 134217728 values"), "{err}");
        assert!(err.contains("--max-memory"), "{err}");
        assert!(peak < REFUSAL_BUDGET, "{budget:?}: peak {peak} bytes");
        assert!(!out.exists());
    }
}
