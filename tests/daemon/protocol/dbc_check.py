#!/usr/bin/env python3
"""Checks docs/gantryd.dbc against the grammar of the lines it uses (BO_, SG_ with multiplexing,
CM_, VAL_) and against the protocol: every frame of docs/job-protocol.md (cansend and candump
lines) must select a defined multiplexer value, and every signal of that value must lie inside the
frame's real length. Not a replacement for cantools (not packaged in Debian); a structural check
that keeps the DBC and the protocol document in step.

usage: dbc_check.py DBC JOB_PROTOCOL_MD
"""
import re
import sys

BO = re.compile(r'^BO_ (\d+) ([A-Za-z_][A-Za-z0-9_]*): ([0-8]) ([A-Za-z_][A-Za-z0-9_]*)$')
SG = re.compile(r'^ SG_ ([A-Za-z_][A-Za-z0-9_]*) (M|m\d+) ?: (\d+)\|(\d+)@([01])([+-]) '
                r'\(([-0-9.eE]+),([-0-9.eE]+)\) \[([-0-9.eE]+)\|([-0-9.eE]+)\] "([^"]*)" '
                r'([A-Za-z_][A-Za-z0-9_]*)$')
CM = re.compile(r'^CM_ (BO_ \d+|SG_ \d+ [A-Za-z_][A-Za-z0-9_]*) "[^"]*";$')
VAL = re.compile(r'^VAL_ (\d+) ([A-Za-z_][A-Za-z0-9_]*)((?: \d+ "[^"]*")+) ;$')
HEADER = {'VERSION ""', 'NS_ :', 'BS_:', 'BU_: gantryd gantryctl'}


def fail(msg):
    print('dbc_check: ' + msg)
    sys.exit(1)


def main(dbc_path, doc_path):
    messages = {}
    current = None
    vals = {}
    in_ns = False
    for no, raw in enumerate(open(dbc_path, encoding='ascii'), 1):
        line = raw.rstrip('\n')
        if line == '':
            current = None
            in_ns = False
            continue
        if line == 'NS_ :':
            in_ns = True
            continue
        if in_ns and line.startswith('\t'):
            continue
        if line in HEADER:
            continue
        m = BO.match(line)
        if m:
            mid = int(m.group(1))
            if mid in messages:
                fail(f'{no}: message {mid} twice')
            current = messages[mid] = {'name': m.group(2), 'dlc': int(m.group(3)), 'mux': None,
                                       'signals': []}
            continue
        m = SG.match(line)
        if m:
            if current is None:
                fail(f'{no}: SG_ outside a BO_')
            name, kind, start, size = m.group(1), m.group(2), int(m.group(3)), int(m.group(4))
            if m.group(5) != '1':
                fail(f'{no}: {name}: the protocol is little-endian (@1)')
            if start + size > 8 * current['dlc']:
                fail(f'{no}: {name} does not fit the message')
            if kind == 'M':
                if current['mux'] is not None:
                    fail(f'{no}: two multiplexers')
                current['mux'] = (name, start, size)
            else:
                current['signals'].append((name, int(kind[1:]), start, size))
            continue
        if CM.match(line):
            continue
        m = VAL.match(line)
        if m:
            pairs = re.findall(r' (\d+) "([^"]*)"', m.group(3))
            vals[(int(m.group(1)), m.group(2))] = {int(k): v for k, v in pairs}
            continue
        fail(f'{no}: line not understood: {line!r}')

    for mid, msg in messages.items():
        if msg['mux'] is None:
            fail(f'{msg["name"]}: no multiplexer')
        names = vals.get((mid, msg['mux'][0]))
        if not names:
            fail(f'{msg["name"]}: no VAL_ for the multiplexer')
        for name, value, start, size in msg['signals']:
            if value not in names:
                fail(f'{name}: multiplexer value {value} has no VAL_ name')
        # No two signals of one multiplexer value overlap, nor with the multiplexer.
        for value in names:
            used = set(range(msg['mux'][1], msg['mux'][1] + msg['mux'][2]))
            for name, v, start, size in msg['signals']:
                if v != value:
                    continue
                bits = set(range(start, start + size))
                if used & bits:
                    fail(f'{name} overlaps another signal of value {value}')
                used |= bits

    frames = []
    text = open(doc_path, encoding='utf-8').read()
    for m in re.finditer(r'cansend vcan0 ([0-9A-Fa-f]{3})#([0-9A-Fa-f.]*)', text):
        data = bytes.fromhex(m.group(2).replace('.', ''))
        frames.append((int(m.group(1), 16), data, m.group(0)))
    for m in re.finditer(r'^  vcan0  ([0-9A-F]{3})   \[(\d)\]  ((?:[0-9A-F]{2} ?)*)$', text, re.M):
        data = bytes.fromhex(m.group(3).replace(' ', ''))
        if len(data) != int(m.group(2)):
            fail(f'length mismatch in {m.group(0)!r}')
        frames.append((int(m.group(1), 16), data, m.group(0).strip()))
    if len(frames) < 20:
        fail(f'only {len(frames)} frames found in {doc_path}')
    for fid, data, where in frames:
        msg = messages.get(fid)
        if msg is None:
            fail(f'{where}: id {fid:#x} not in the DBC')
        value = data[0]
        if value not in vals[(fid, msg['mux'][0])]:
            fail(f'{where}: {msg["mux"][0]} {value:#x} not in the DBC')
        for name, v, start, size in msg['signals']:
            if v == value and start + size > 8 * len(data):
                fail(f'{where}: signal {name} reaches beyond the {len(data)} bytes of the frame')
    print(f'dbc_check: {len(messages)} messages, '
          f'{sum(len(m["signals"]) + 1 for m in messages.values())} signals, '
          f'{len(frames)} documented frames decoded')


if __name__ == '__main__':
    main(sys.argv[1], sys.argv[2])
