//! Honest files: what a run or a sweep leaves on disk when writing fails, when the directory
//! holds an earlier run, and where its errors point.

use std::path::Path;

use crate::util::{root, shoal, temp_dir, write};

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json")).expect("JSON")
}

/// A 64 KiB tmpfs at `dir` (a full disk within a second of the flagship), if this machine
/// lets the test mount one (root in a container that allows it); unmounted on drop.
struct SmallDisk(std::path::PathBuf);

impl SmallDisk {
    fn mount(dir: &Path) -> Option<Self> {
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(dir)
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Self(dir.to_path_buf()))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_run_that_fills_the_disk_exits_2_and_leaves_no_summary_that_says_still_running() {
    let dir = temp_dir("files-full");
    // A real full file system where the machine allows a mount; else trajectory.csv on
    // /dev/full, where every write fails with ENOSPC as on a full disk.
    let disk = SmallDisk::mount(&dir);
    if disk.is_none() {
        eprintln!("(no tmpfs mount here: trajectory.csv on /dev/full instead)");
        std::os::unix::fs::symlink("/dev/full", dir.join("trajectory.csv")).expect("symlink");
    }
    let out = shoal()
        .args(["run", "--quiet"])
        .arg(root().join("scenarios/fleet-5-bluerov2-hull-aware.toml"))
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(!dir.join("summary.json.tmp").exists(), "no temporary file is left");
    // No summary (not even a small one fits), or one that says the run stopped and why: never
    // a checkpoint saying "still running", as before.
    if dir.join("summary.json").exists() {
        let s = summary(&dir);
        assert_eq!(s["verdict"], "interrupted");
        let why = s["stop_reason"].as_str().expect("stop reason");
        assert!(why.contains("by an error") && why.contains("No space left on device"), "{why}");
    }
    drop(disk);
}

#[test]
fn files_an_earlier_run_left_in_the_directory_do_not_pass_for_this_runs() {
    let dir = temp_dir("files-stale");
    let text = std::fs::read_to_string(root().join("scenarios/paper-5-2.toml")).expect("paper");
    let with_mcap = write(&dir, "mcap.toml", &text.replace("[output]\n", "[output]\nmcap = true\n"));
    let run = |scenario: &Path| {
        let out =
            shoal().args(["run", "--quiet"]).arg(scenario).arg("--out").arg(dir.join("run")).output().expect("run");
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    };
    run(&with_mcap);
    let run_dir = dir.join("run");
    assert!(run_dir.join("trajectory.mcap").is_file());
    // An earlier run's video and frames, and a file of the user's beside them.
    std::fs::write(run_dir.join("video.mp4"), b"old").expect("video");
    std::fs::create_dir_all(run_dir.join("frames")).expect("frames");
    std::fs::write(run_dir.join("frames/frame_000001.png"), b"old").expect("frame");
    std::fs::write(run_dir.join("notes.txt"), b"mine").expect("notes");
    run(&root().join("scenarios/paper-5-2.toml"));
    for stale in ["trajectory.mcap", "video.mp4", "frames"] {
        assert!(!run_dir.join(stale).exists(), "{stale} of the earlier run is still there");
    }
    assert!(run_dir.join("notes.txt").is_file(), "what is not shoal's stays");
    assert_eq!(summary(&run_dir)["verdict"], "pass");
}

#[test]
fn a_sweep_that_cannot_write_its_csv_fails_before_running() {
    let dir = temp_dir("files-sweep-out");
    let not_a_dir = write(&dir, "plain.txt", "a file, not a folder");
    let sweep = |out: &Path| {
        shoal()
            .arg("sweep")
            .arg(root().join("scenarios/paper-5-2.toml"))
            .args(["--param", "law.w-p=0.8,1.0", "--quiet", "--out"])
            .arg(out)
            .output()
            .expect("sweep")
    };
    for (out, why) in [(not_a_dir.join("x.csv"), "cannot create"), (dir.clone(), "is a directory")] {
        let r = sweep(&out);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{}: {err}", out.display());
        assert!(err.contains("--out") && err.contains(why), "{err}");
    }
    let left: Vec<_> = std::fs::read_dir(&dir).expect("dir").flatten().map(|e| e.file_name()).collect();
    assert_eq!(left, [std::ffi::OsString::from("plain.txt")], "nothing else written");
}

#[test]
fn a_sweep_error_points_into_the_users_file() {
    // paper-5-2.toml has `w-p = 0.8` on line 14; the sweep validates a rewritten table, whose
    // line 19 the error used to name.
    let paper = root().join("scenarios/paper-5-2.toml");
    let line = std::fs::read_to_string(&paper).expect("paper").lines().position(|l| l.starts_with("w-p")).expect("w-p");
    for (value, reason) in [("-1", "must be within"), ("\"x\"", "invalid type")] {
        let out = shoal()
            .arg("sweep")
            .arg(&paper)
            .args(["--param", &format!("law.w-p=0.8,{value}"), "--quiet", "--out"])
            .arg(temp_dir("files-sweep-pos").join("x.csv"))
            .output()
            .expect("sweep");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        let want = format!("paper-5-2.toml:{}:1: law.w-p: {reason}", line + 1);
        assert!(err.contains(&want), "want `{want}` in: {err}");
        assert!(err.contains(&format!("(the sweep sets law.w-p = {value})")), "{err}");
    }
}
