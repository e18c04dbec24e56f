"""Fuzzing the CSV parsers: any input either loads or raises InvalidInputError with a message;
nothing else escapes."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ropewind.exceptions import InvalidInputError
from ropewind.path.teach import load_points_csv, load_teach_csv

NUM = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-5, 5).map(str),
    st.sampled_from(["", " ", "x", "1e400", "--1", "0x1", "nan", "1,2"]),
)
LINE = st.lists(NUM, min_size=0, max_size=6).map(",".join)
HEADER = st.sampled_from(["t,x,y,z", "x,y,z", "t,x,y", "", "a,b,c,d", "T, X, Y, Z"])
TEXT = st.tuples(HEADER, st.lists(LINE, max_size=12)).map(lambda h: "\n".join([h[0], *h[1]]))
RAW = st.one_of(TEXT, st.binary(max_size=200).map(lambda b: b.decode("latin-1")))


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=RAW)
def test_parsers_load_or_raise_clearly(tmp_path, text):
    p = tmp_path / "f.csv"
    p.write_text(text, encoding="latin-1")
    for load in (load_teach_csv, load_points_csv):
        try:
            out = load(p)
        except InvalidInputError as e:
            assert str(e)
            continue
        arr = out.positions if hasattr(out, "positions") else np.asarray(out)
        assert np.all(np.isfinite(arr))  # what loads is usable
