"""The bad-scenario table: (id, file content, expected field path, phrase the message must
contain); tests/scenario/test_scenario_errors.py and tests/faults/test_bad_input.py run it."""

from __future__ import annotations

from hilbench.scenario import MAX_FILE_BYTES

BOMB = (
    "\n".join(
        ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
        + [
            f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]"
            for p, c in zip("abcdefgh", "bcdefghi", strict=True)
        ]
    )
    + "\n"
)

# (id, file content, expected field path, phrase the message must contain)
BAD: list[tuple[str, str | bytes, str, str]] = [
    # --- the file and the document as a whole
    ("empty-file", "", "<top-level>", "got an empty document"),
    ("only-comment", "# nothing here\n", "<top-level>", "got an empty document"),
    ("top-list", "- seed: 1\n", "<top-level>", "expected a mapping of scenario fields, got a list"),
    ("top-scalar", "hello\n", "<top-level>", "got 'hello'"),
    ("not-utf8", b"name: caf\xe9\n", "<file>", "expected UTF-8 text, got byte 0xe9"),
    ("non-printable", "name: a\x07b\n", "<file>", "expected printable text, got character U+0007"),
    (
        "huge-file",
        "name: " + "x" * (MAX_FILE_BYTES + 10) + "\n",
        "<file>",
        f"expected at most {MAX_FILE_BYTES} bytes",
    ),
    (
        "two-documents",
        "seed: 1\n---\nseed: 2\n",
        "<top-level>",
        "expected a single document in the stream but found another document",
    ),
    # --- broken YAML (line:column)
    ("unclosed-flow", "seed: [1\n", "seed", "syntax error at line 2, column 1"),
    (
        "bad-indent",
        "track:\n    kind: tanh\n  lead_in_m: 150\n",
        "<top-level>",
        "syntax error at line 3, column 3",
    ),
    ("tab-indent", "\tseed: 1\n", "<top-level>", "syntax error at line 1, column 1"),
    ("unclosed-quote", "seed: 1\nname: 'abc\n", "<top-level>", "while scanning a quoted scalar"),
    ("mapping-in-scalar", "seed: 1: 2\n", "<top-level>", "mapping values are not allowed"),
    # --- YAML features refused
    ("billion-laughs", BOMB, "a", "expected no YAML anchors"),
    ("alias", "seed: *x\n", "seed", "expected no YAML aliases"),
    ("merge-key", "base: &b {np: 3}\ncontroller:\n  <<: *b\n", "base", "no YAML anchors"),
    ("explicit-tag", "seed: !!int 3\n", "seed", "expected no explicit YAML tags"),
    (
        "python-tag",
        "name: !!python/object/apply:os.system ['true']\n",
        "name",
        "no explicit YAML tags",
    ),
    (
        "too-deep",
        "name: " + "[" * 40 + "]" * 40 + "\n",
        "name" + "[0]" * 16,
        "expected nesting at most",
    ),
    (
        "too-many-nodes",
        "description: [" + "1, " * 20000 + "]\n",
        "description[9997]",
        "expected at most 10000 YAML nodes",
    ),
    ("duplicate-key", "seed: 1\nseed: 2\n", "seed", "got duplicate key 'seed' at line 2"),
    ("duplicate-nested", "controller:\n  np: 20\n  np: 30\n", "controller.np", "duplicate key"),
    ("int-key", "1: x\n", "<top-level>", "expected string keys, got key '1'"),
    ("collection-key", "? [a]\n: 1\n", "<top-level>", "expected string keys"),
    # --- wrong types
    ("float-for-int", "seed: 1.5\n", "seed", "expected an integer >= 0"),
    ("float-for-int-deep", "controller:\n  np: 20.0\n", "controller.np", "got 20.0"),
    ("word-for-number", "speed_kmh: fast\n", "speed_kmh", "expected a number > 0 and <= 300"),
    ("quoted-number", "speed_kmh: '120'\n", "speed_kmh", "got '120'"),
    ("leading-zero", "seed: 010\n", "seed", "got '010'"),
    (
        "int-for-bool",
        "controller:\n  osqp:\n    polish: 1\n",
        "controller.osqp.polish",
        "expected true or false, got 1",
    ),
    (
        "yaml11-no",
        "controller:\n  osqp:\n    polish: no\n",
        "controller.osqp.polish",
        "expected true or false, got 'no'",
    ),
    ("scalar-for-block", "track: 5\n", "track", "expected a mapping of settings, got 5"),
    ("list-for-block", "controller: [1, 2]\n", "controller", "got a list"),
    ("null-not-allowed", "ts_s: null\n", "ts_s", "got null"),
    ("number-for-string", "name: 5\n", "name", "expected a string, got 5"),
    ("bad-literal", "delay:\n  kind: gausian\n", "delay.kind", "(did you mean 'gaussian'?)"),
    ("bad-literal-deep", "bus:\n  interface: can0\n", "bus.interface", "expected one of 'auto'"),
    # --- unknown keys at several depths
    ("unknown-top", "sped_kmh: 100\n", "sped_kmh", "(did you mean 'speed_kmh'?)"),
    (
        "unknown-depth2",
        "controller:\n  npp: 3\n",
        "controller.npp",
        "unknown key 'npp': expected one of kind, solver, np, nc",
    ),
    (
        "unknown-depth3",
        "controller:\n  horizon:\n    np_mn: 3\n",
        "controller.horizon.np_mn",
        "did you mean 'np_min'?",
    ),
    ("unknown-no-match", "zzzz: 1\n", "zzzz", "expected one of name, description, seed"),
    # --- out of range
    ("too-fast", "speed_kmh: 400\n", "speed_kmh", "expected a number > 0 and <= 300, got 400"),
    ("ts-too-small", "ts_s: 0.0001\n", "ts_s", ">= 0.005"),
    ("negative-seed", "seed: -1\n", "seed", "expected an integer >= 0"),
    (
        "np-min-low",
        "controller:\n  horizon:\n    np_min: 1\n",
        "controller.horizon.np_min",
        "expected an integer >= 2 and <= 200, got 1",
    ),
    ("nullable-range", "duration_s: -1\n", "duration_s", "<= 3600, or null, got -1"),
    ("infinite", "controller:\n  q_yaw: .inf\n", "controller.q_yaw", "expected a finite number"),
    ("nan", "delay:\n  mean_s: .nan\n", "delay.mean_s", "expected a finite number"),
    # --- cross-field validators (the field path of the model that raised)
    (
        "np-min-gt-max",
        "controller:\n  horizon:\n    np_min: 50\n    np_max: 10\n",
        "controller.horizon",
        "np_min must not exceed np_max",
    ),
    ("nc-gt-np", "controller:\n  np: 10\n  nc: 12\n", "controller", "nc must not exceed np"),
    (
        "peak-twice",
        "delay:\n  kind: gaussian\n  peak_s: 0.04\n  peak_ts: 2\n",
        "delay",
        "give peak_s or peak_ts, not both",
    ),
    ("constant-no-value", "delay:\n  kind: constant\n", "delay", "needs value_s"),
    ("trace-no-file", "delay:\n  kind: trace\n", "delay", "needs trace_file"),
    ("gaussian-no-peak", "delay:\n  kind: gaussian\n", "delay", "needs peak_s or peak_ts"),
    (
        "dt-gt-ts",
        "ts_s: 0.005\nplant:\n  dt_s: 0.01\n",
        "<top-level>",
        "plant.dt_s must not exceed ts_s",
    ),
    # --- trace files must stay inside the scenario's tree or scenarios/
    (
        "trace-dotdot",
        "delay:\n  kind: trace\n  trace_file: ../outside.txt\n",
        "delay.trace_file",
        "no '..' escape",
    ),
    (
        "trace-absolute",
        "delay:\n  kind: trace\n  trace_file: /etc/hostname\n",
        "delay.trace_file",
        "no absolute path elsewhere",
    ),
    (
        "trace-missing",
        "delay:\n  kind: trace\n  trace_file: traces/none.txt\n",
        "delay.trace_file",
        "expected an existing file, got 'traces/none.txt'",
    ),
    (
        "trace-symlink-out",
        "delay:\n  kind: trace\n  trace_file: link.txt\n",
        "delay.trace_file",
        "no '..' escape",
    ),
]
