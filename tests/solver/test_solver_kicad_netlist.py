"""KiCad netlists without FreeCAD: a KiCad 8 export (version "E", everything quoted) and a KiCad 5
export (version D, bare atoms) of the same small touch-LED circuit parse to the same parts,
footprints, values and connectivity; single-pin nets are marked, empty nets dropped; broken or
inconsistent files give KicadNetlistError naming the file and the line of the fault."""

import random

import pytest

from ImoldWorkbench.Solver.kicad_netlist import (KicadNetlistError, load_kicad_netlist,
                                                 parse_kicad_netlist)

# Written after Eeschema 8's File > Export > Netlist (KiCad format): design header, components
# with fields / libsource / property / sheetpath / tstamps, libparts, libraries, then nets with
# pinfunction and pintype; an unconnected pin gets its own "unconnected-(...)" net.
KICAD8 = '''(export (version "E")
  (design
    (source "/home/me/touch_led/touch_led.kicad_sch")
    (date "2024-05-02T10:21:07+0200")
    (tool "Eeschema 8.0.2")
    (sheet (number "1") (name "/") (tstamps "/")
      (title_block
        (title "Touch LED")
        (company)
        (rev "A")
        (date)
        (source "touch_led.kicad_sch")
        (comment (number "1") (value "")))))
  (components
    (comp (ref "D1")
      (value "LED red")
      (footprint "LED_SMD:LED_0603_1608Metric")
      (datasheet "~")
      (description "Light emitting diode")
      (fields
        (field (name "Footprint") "LED_SMD:LED_0603_1608Metric")
        (field (name "Datasheet") "~")
        (field (name "Description") "Light emitting diode")
        (field (name "MPN") "APT1608EC"))
      (libsource (lib "Device") (part "LED") (description "Light emitting diode"))
      (property (name "Sheetname") (value "Root"))
      (property (name "Sheetfile") (value "touch_led.kicad_sch"))
      (property (name "exclude_from_bom"))
      (sheetpath (names "/") (tstamps "/"))
      (tstamps "3c1f0e2a-5b7d-4e61-9a0c-1d2e3f405162"))
    (comp (ref "R1")
      (value "330")
      (footprint "Resistor_SMD:R_0603_1608Metric")
      (datasheet "~")
      (fields
        (field (name "Footprint") "Resistor_SMD:R_0603_1608Metric")
        (field (name "Datasheet") "~"))
      (libsource (lib "Device") (part "R") (description "Resistor"))
      (property (name "Sheetname") (value "Root"))
      (sheetpath (names "/") (tstamps "/"))
      (tstamps "7a2b9c4d-0e1f-4a2b-8c3d-4e5f60718293"))
    (comp (ref "J1")
      (value "FFC 4p")
      (footprint "Connector_FFC-FPC:Hirose_FH12-4S-0.5SH_1x04-1MP_P0.50mm_Horizontal")
      (libsource (lib "Connector_Generic") (part "Conn_01x04"))
      (sheetpath (names "/") (tstamps "/"))
      (tstamps "aa11bb22-cc33-4d44-8e55-ff6677889900"))
    (comp (ref "TP1")
      (value "TOUCH")
      (footprint "iMold:TouchPad_Circle_D10mm")
      (libsource (lib "Connector") (part "TestPoint"))
      (tstamps "0b1c2d3e-4f50-4617-8293-a4b5c6d7e8f9")))
  (libparts
    (libpart (lib "Device") (part "LED")
      (description "Light emitting diode")
      (footprints (fp "LED*") (fp "LED_SMD:*"))
      (pins
        (pin (num "1") (name "K") (type "passive"))
        (pin (num "2") (name "A") (type "passive")))))
  (libraries
    (library (logical "Device") (uri "/usr/share/kicad/symbols//Device.kicad_sym")))
  (nets
    (net (code "1") (name "+3V3") (class "Default")
      (node (ref "J1") (pin "1") (pinfunction "Pin_1") (pintype "passive"))
      (node (ref "R1") (pin "1") (pintype "passive")))
    (net (code "2") (name "/LED_A") (class "Default")
      (node (ref "D1") (pin "2") (pinfunction "A") (pintype "passive"))
      (node (ref "R1") (pin "2") (pintype "passive")))
    (net (code "3") (name "GND") (class "Default")
      (node (ref "D1") (pin "1") (pinfunction "K") (pintype "passive"))
      (node (ref "J1") (pin "2") (pinfunction "Pin_2") (pintype "passive")))
    (net (code "4") (name "/TOUCH") (class "Default")
      (node (ref "J1") (pin "3") (pinfunction "Pin_3") (pintype "passive"))
      (node (ref "TP1") (pin "1") (pinfunction "1") (pintype "passive")))
    (net (code "5") (name "unconnected-(J1-Pin_4-Pad4)") (class "Default")
      (node (ref "J1") (pin "4") (pinfunction "Pin_4") (pintype "passive+no_connect")))
    (net (code "6") (name "/EMPTY") (class "Default"))))
'''

# The same circuit as Eeschema 5.1 writes it: version D, strings quoted only when they hold
# spaces, (tstamp ...) singular, single-pin nets named Net-(...).
KICAD5 = '''(export (version D)
  (design
    (source /home/me/touch_led/touch_led.sch)
    (date "Thu 02 May 2024 10:21:07 CEST")
    (tool "Eeschema (5.1.10)-1")
    (sheet (number 1) (name /) (tstamps /)
      (title_block
        (title "Touch LED")
        (company)
        (rev A)
        (date)
        (source touch_led.sch)
        (comment (number 1) (value "")))))
  (components
    (comp (ref D1)
      (value "LED red")
      (footprint LED_SMD:LED_0603_1608Metric)
      (datasheet ~)
      (fields
        (field (name MPN) APT1608EC))
      (libsource (lib Device) (part LED) (description "Light emitting diode"))
      (sheetpath (names /) (tstamps /))
      (tstamp 5E8A1C2B))
    (comp (ref R1)
      (value 330)
      (footprint Resistor_SMD:R_0603_1608Metric)
      (datasheet ~)
      (libsource (lib Device) (part R) (description Resistor))
      (sheetpath (names /) (tstamps /))
      (tstamp 5E8A1C3D))
    (comp (ref J1)
      (value "FFC 4p")
      (footprint Connector_FFC-FPC:Hirose_FH12-4S-0.5SH_1x04-1MP_P0.50mm_Horizontal)
      (libsource (lib Connector_Generic) (part Conn_01x04) (description "Generic connector"))
      (sheetpath (names /) (tstamps /))
      (tstamp 5E8A1C4F))
    (comp (ref TP1)
      (value TOUCH)
      (footprint iMold:TouchPad_Circle_D10mm)
      (libsource (lib Connector) (part TestPoint) (description "test point"))
      (sheetpath (names /) (tstamps /))
      (tstamp 5E8A1C60)))
  (libparts
    (libpart (lib Device) (part R)
      (description Resistor)
      (footprints
        (fp R_*))
      (fields
        (field (name Reference) R)
        (field (name Value) R))
      (pins
        (pin (num 1) (name ~) (type passive))
        (pin (num 2) (name ~) (type passive)))))
  (libraries
    (library (logical Device)
      (uri /usr/share/kicad/library/Device.lib)))
  (nets
    (net (code 1) (name +3V3)
      (node (ref J1) (pin 1))
      (node (ref R1) (pin 1)))
    (net (code 2) (name /LED_A)
      (node (ref D1) (pin 2))
      (node (ref R1) (pin 2)))
    (net (code 3) (name GND)
      (node (ref D1) (pin 1))
      (node (ref J1) (pin 2)))
    (net (code 4) (name /TOUCH)
      (node (ref J1) (pin 3))
      (node (ref TP1) (pin 1)))
    (net (code 5) (name "Net-(J1-Pad4)")
      (node (ref J1) (pin 4)))))
'''

def _line_of(text, needle):
    return text[:text.index(needle)].count("\n") + 1


CONNECTIVITY = {"+3V3": [("J1", "1"), ("R1", "1")], "/LED_A": [("D1", "2"), ("R1", "2")],
                "GND": [("D1", "1"), ("J1", "2")], "/TOUCH": [("J1", "3"), ("TP1", "1")]}
FOOTPRINTS = {"D1": "LED_SMD:LED_0603_1608Metric", "R1": "Resistor_SMD:R_0603_1608Metric",
              "J1": "Connector_FFC-FPC:Hirose_FH12-4S-0.5SH_1x04-1MP_P0.50mm_Horizontal",
              "TP1": "iMold:TouchPad_Circle_D10mm"}
VALUES = {"D1": "LED red", "R1": "330", "J1": "FFC 4p", "TP1": "TOUCH"}


@pytest.mark.parametrize("text,version,nc_name", [
    (KICAD8, "E", "unconnected-(J1-Pin_4-Pad4)"), (KICAD5, "D", "Net-(J1-Pad4)")])
def test_both_versions_give_the_same_parts_and_connectivity(text, version, nc_name):
    nl = parse_kicad_netlist(text, "touch_led.net")
    assert nl.version == version and nl.source == "touch_led.net"
    assert [c.ref for c in nl.components] == ["D1", "R1", "J1", "TP1"]
    for c in nl.components:
        assert c.footprint == FOOTPRINTS[c.ref]
        assert c.footprint_name == FOOTPRINTS[c.ref].split(":", 1)[1]
        assert c.value == VALUES[c.ref]
        assert isinstance(c.value, str)
    assert nl.component("D1").fields["MPN"] == "APT1608EC"
    assert nl.component("R1").lib_id == "Device:R"
    # "/EMPTY" (KiCad 8 only) has no node and is dropped; the single-pin net is kept, marked
    assert [n.name for n in nl.nets] == ["+3V3", "/LED_A", "GND", "/TOUCH", nc_name]
    assert [n.code for n in nl.nets] == [1, 2, 3, 4, 5]
    for n in nl.nets[:4]:
        assert n.nodes == CONNECTIVITY[n.name] and not n.is_unconnected
    assert nl.nets[4].nodes == [("J1", "4")] and nl.nets[4].is_unconnected
    assert nl.net_of("R1", "2").name == "/LED_A"
    assert nl.net_of("R1", 2).name == "/LED_A"           # a pin number given as int
    assert nl.net_of("D1", "3") is None
    assert nl.net_pins(include_unconnected=False) == {
        name: ["%s.%s" % node for node in nodes] for name, nodes in CONNECTIVITY.items()}
    with pytest.raises(KeyError, match="U9"):
        nl.component("U9")


def test_kicad8_details_fields_properties_pin_functions():
    nl = parse_kicad_netlist(KICAD8, "touch_led.net")
    d1 = nl.component("D1")
    assert d1.fields["Footprint"] == "LED_SMD:LED_0603_1608Metric"
    assert d1.fields["Sheetname"] == "Root"              # a property joins the fields
    assert d1.fields["exclude_from_bom"] == ""           # a property without value
    assert d1.line == 15
    led = nl.net("/LED_A")
    assert led.pin_functions == {("D1", "2"): "A"}
    assert led.pin_types[("R1", "2")] == "passive"
    assert nl.net("unconnected-(J1-Pin_4-Pad4)").pin_types[("J1", "4")] == "passive+no_connect"


def test_footprint_taken_from_the_field_when_the_comp_has_none():
    text = KICAD8.replace('(footprint "Resistor_SMD:R_0603_1608Metric")\n', "", 1)
    assert parse_kicad_netlist(text).component("R1").footprint == \
        "Resistor_SMD:R_0603_1608Metric"


def test_missing_footprint_is_an_error_naming_every_ref_unless_allowed():
    text = KICAD5.replace("(footprint iMold:TouchPad_Circle_D10mm)", "(footprint \"\")")
    text = text.replace("(footprint LED_SMD:LED_0603_1608Metric)", "")
    with pytest.raises(KicadNetlistError) as exc:
        parse_kicad_netlist(text, "board.net")
    msg = str(exc.value)
    assert msg.startswith("board.net, line 15: 2 components without a footprint")
    assert "D1 (line 15)" in msg
    assert "TP1 (line %d)" % _line_of(text, "(comp (ref TP1)") in msg
    nl = parse_kicad_netlist(text, "board.net", require_footprints=False)
    assert nl.component("TP1").footprint == "" and nl.component("TP1").footprint_name == ""


def test_load_from_disk_and_unreadable_files(tmp_path):
    path = tmp_path / "touch_led.net"
    path.write_text(KICAD8, encoding="utf-8")
    nl = load_kicad_netlist(path)
    assert nl.source == str(path) and len(nl.components) == 4
    with pytest.raises(KicadNetlistError, match="cannot read the file"):
        load_kicad_netlist(tmp_path / "absent.net")
    bad = tmp_path / "latin1.net"
    bad.write_bytes('(export (version "E") (components (comp (ref "R\xe9")))'.encode("latin-1"))
    with pytest.raises(KicadNetlistError, match="not UTF-8"):
        load_kicad_netlist(bad)


@pytest.mark.parametrize("edit,line_needle,reason", [
    # s-expression syntax: an unclosed list, a stray ')' and an unterminated string
    (lambda t: t.replace('(node (ref "R1") (pin "2") (pintype "passive")))',
                         '(node (ref "R1") (pin "2") (pintype "passive"))'),
     "(export", "never closed"),
    (lambda t: t + " ) \n", " ) \n", "unexpected ')'"),
    (lambda t: t[:t.index('(value "330")') + 10], '(value "33', "unterminated string"),
    # structure
    (lambda t: t.replace('(node (ref "D1") (pin "2")', '(node (pin "2")'), '(node (pin "2")',
     "net '/LED_A' node has no (ref ...)"),
    (lambda t: t.replace('(node (ref "R1") (pin "2")', '(node (ref "R1")'),
     '(node (ref "R1") (pintype "passive")))\n    (net (code "3")',
     "node R1 has no (pin ...)"),
    (lambda t: t.replace('(node (ref "TP1")', '(node (ref "TP9")'), '(node (ref "TP9")',
     "'TP9', which is not among the components"),
    (lambda t: t.replace('(comp (ref "J1")', '(comp (ref "R1")'), '(comp (ref "R1")\n      '
     '(value "FFC', "component 'R1' appears twice (first at line %d)"
     % _line_of(KICAD8, '(comp (ref "R1")')),
    (lambda t: t.replace('(net (code "4") (name "/TOUCH")', '(net (code "4") (name "GND")'),
     '(net (code "4")', "net name 'GND' is used twice"),
    (lambda t: t.replace('(node (ref "TP1") (pin "1")', '(node (ref "D1") (pin "1")'),
     '(net (code "4")', "pin D1.1 is in net '/TOUCH' and in net 'GND'"),
    (lambda t: t.replace('(code "2")', '(code "two")'), '(code "two")',
     "net code 'two' is not an integer"),
    (lambda t: t.replace('(comp (ref "TP1")', '(comp (ref)'), "(comp (ref)",
     "component: (ref) has no value"),
    (lambda t: t.replace('(components', '(componentz'), "(export", "no (components ...)"),
])
def test_malformed_netlists_name_file_line_and_reason(edit, line_needle, reason):
    text = edit(KICAD8)
    assert text != KICAD8
    with pytest.raises(KicadNetlistError) as exc:
        parse_kicad_netlist(text, "board.net")
    err = exc.value
    assert err.source == "board.net"
    assert err.line == _line_of(text, line_needle), str(err)
    assert reason in err.reason, str(err)
    assert str(err).startswith("board.net, line %d: " % err.line)


@pytest.mark.parametrize("text,reason", [
    ("", "no s-expression"),
    ("(kicad_pcb (version 20221018))", "not a KiCad netlist: the file starts with (kicad_pcb"),
    ('(export (version "E"))\n(export)', "more than one top-level"),
    ("R1 10k\nR2 1k\n", "outside any list"),
    ("((export))", "starts with (? ...)"),
])
def test_not_a_netlist(text, reason):
    with pytest.raises(KicadNetlistError) as exc:
        parse_kicad_netlist(text, "x.net")
    assert reason in str(exc.value)
    assert isinstance(exc.value, ValueError)


def test_netlist_without_nets_has_components_only():
    nl = parse_kicad_netlist('(export (version "E") (components (comp (ref "R1") (value "1k") '
                             '(footprint "R:R_0402"))))')
    assert [c.ref for c in nl.components] == ["R1"] and nl.nets == []
    assert nl.net_of("R1", "1") is None


def test_mangled_files_give_a_netlist_or_a_netlist_error_never_another_exception():
    rng = random.Random(11)
    tokens = ["(", ")", '"', "(node)", "(ref)", "(pin)", "(comp)", "(net)", "(fields (field))",
              "(property)", "(code)", "(name)", "(footprint)", " "]
    outcomes = {"ok": 0, "error": 0}
    for _ in range(400):
        text = KICAD8 if rng.random() < 0.5 else KICAD5
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(text))
            if rng.random() < 0.5:
                text = text[:i] + text[i + rng.randint(1, 30):]          # cut a piece out
            else:
                text = text[:i] + rng.choice(tokens) + text[i:]          # insert a token
        try:
            parse_kicad_netlist(text, "m.net")
            outcomes["ok"] += 1
        except KicadNetlistError as exc:
            assert str(exc).startswith("m.net, line ")
            outcomes["error"] += 1
    assert outcomes["ok"] > 20 and outcomes["error"] > 100
