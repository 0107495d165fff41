"""The code generator on awkward layouts uarm.dbc does not use yet: a changed catalogue stays bit-exact.

Fields crossing bytes, signed fields inside groups, a 5-byte whole field, reserved bytes, an enum with
gaps, scaled fields with offsets (one sharing a byte), 8- and 64-bit aligned fields: each compared
with cantools on the same synthetic DBC, both directions.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_protocol import codec
from firmware_protocol.catalogue import load_catalogue
from firmware_protocol.errors import SignalValueError

DBC = """VERSION ""

NS_ :
	BA_DEF_
	BA_
	VAL_
	BA_DEF_DEF_

BS_:

BU_: HOST NODE

BO_ 256 ODD: 8 HOST
 SG_ a : 0|12@1- (1,0) [-2048|2047] "" NODE
 SG_ b : 12|12@1+ (1,0) [0|4000] "" NODE
 SG_ c : 24|5@1+ (1,0) [0|31] "" NODE
 SG_ mode : 29|3@1+ (1,0) [0|5] "" NODE
 SG_ temp : 40|16@1+ (0.5,-10) [-10|32757.5] "degC" NODE
 SG_ d : 56|8@1- (1,0) [-128|127] "" NODE

BO_ 512 WIDE: 8 NODE
 SG_ big : 0|40@1- (1,0) [-549755813888|549755813887] "" HOST
 SG_ small : 40|4@1+ (0.25,1) [1|4.75] "V" HOST
 SG_ flag : 44|1@1+ (1,0) [0|1] "" HOST
 SG_ rest : 48|16@1+ (1,0) [0|65535] "" HOST

BO_ 768 WORD: 8 NODE
 SG_ word : 0|64@1+ (1,0) [0|18446744073709551615] "" HOST

BO_ 1024 GAP: 6 NODE
 SG_ x : 0|8@1+ (1,0) [0|255] "" HOST
 SG_ y : 32|12@1+ (0.01,0) [0|40.95] "" HOST

BA_DEF_ SG_  "UarmEnum" STRING ;
BA_DEF_DEF_  "UarmEnum" "";
BA_ "UarmEnum" SG_ 256 mode "Mode";
VAL_ 256 mode 0 "off" 2 "slow" 5 "fast" ;
"""


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    path = tmp_path_factory.mktemp("dbc") / "odd.dbc"
    path.write_text(DBC, encoding="utf-8")
    cat = load_catalogue(path)
    classes, encoders, decoders = codec._build(cat)

    def encode(msg):
        return encoders[type(msg)](msg)

    def decode(fid, data):
        return decoders[fid](data)

    return cat, classes, encode, decode


NAMES = ["ODD", "WIDE", "WORD", "GAP"]


@pytest.mark.parametrize("name", NAMES)
def test_decode_then_encode_agree_with_cantools(built, name):
    cat, classes, encode, decode = built
    spec = cat.spec(name)
    ref = cat.database.get_message_by_name(name)

    @settings(max_examples=300, deadline=None)
    @given(st.binary(min_size=spec.length, max_size=spec.length))
    def check(data):
        want = ref.decode(data, decode_choices=False)
        bad = [s for s in spec.signals if s.kind == "enum" and want[s.name] not in s.choices]
        if bad:
            with pytest.raises(SignalValueError, match=bad[0].name):
                decode(spec.base_id, data)
            return
        msg = decode(spec.base_id, data)
        for s in spec.signals:
            got = getattr(msg, s.name)
            assert got == want[s.name] and (s.kind != "float" or got.hex() == float(want[s.name]).hex())
        values = {s.name: getattr(msg, s.name) for s in spec.signals}
        in_range = all(s.minimum - abs(s.scale) * 1e-6 <= values[s.name] <= s.maximum + abs(s.scale) * 1e-6
                       for s in spec.signals)
        if in_range:
            assert encode(msg)[1] == ref.encode(values, strict=True)
        else:
            with pytest.raises(SignalValueError):
                encode(msg)

    check()


def test_gap_enum_and_shared_float_byte(built):
    cat, classes, encode, _ = built
    odd = classes["ODD"]
    mode = cat.enums["Mode"]
    assert [m.value for m in mode] == [0, 2, 5]
    ok = odd(a=-5, b=4000, c=3, mode=mode.FAST, temp=12.5, d=-1)
    assert encode(ok)[1] == cat.database.get_message_by_name("ODD").encode(
        {"a": -5, "b": 4000, "c": 3, "mode": 5, "temp": 12.5, "d": -1})
    with pytest.raises(SignalValueError, match="field mode: 3 is not one of Mode"):
        encode(odd(a=0, b=0, c=0, mode=3, temp=0.0, d=0))
    with pytest.raises(SignalValueError, match="field b: 4001 outside"):
        encode(odd(a=0, b=4001, c=0, mode=0, temp=0.0, d=0))
    wide = classes["WIDE"]
    with pytest.raises(SignalValueError, match="field small"):
        encode(wide(big=0, small=5.0, flag=True, rest=0))
