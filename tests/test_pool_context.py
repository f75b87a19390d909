"""A sweep started from a process that has already run a threaded kernel (demwf.run, then demwf.sweep, in one
script or notebook): its workers must not be forked, because GNU OpenMP is not fork-safe.  Before the fix the
forked workers aborted ('fork() called from a process already using GNU OpenMP') and the sweep died with
Terminated; run here in a child interpreter so the test's own process stays unthreaded."""

import subprocess
import sys
import textwrap


def test_a_sweep_after_a_threaded_run_in_the_same_process(tmp_path):
    code = textwrap.dedent(f"""
        from demwf import experiments
        from demwf.engines import RunOptions
        from demwf.workflows import runs, sweeps

        if __name__ == "__main__":
            short = {{"n": "200", "t_form": "0.004", "t_relax": "0", "t_settle": "0.001"}}
            opts = RunOptions(progress=False, threads=2)
            exp = experiments.get("pour")
            runs.run_experiment(exp, exp.resolve(short), "reference", root={str(tmp_path)!r}, options=opts)
            assert sweeps.pool_context().get_start_method() == "spawn"
            table, _ = sweeps.run("pour", {{"seed": ["2", "3"], **{{k: [v] for k, v in short.items()}}}},
                                  ["reference"], root={str(tmp_path)!r}, workers=2, progress=False, options=opts)
            print(list(table["status"]))
    """)
    script = tmp_path / "script.py"
    script.write_text(code)
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "['ok', 'ok']" in p.stdout and "fork()" not in p.stderr

