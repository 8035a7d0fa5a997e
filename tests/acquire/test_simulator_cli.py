"""``holoflow device simulate``: a separate process serving Modbus TCP on 127.0.0.1, stopped by SIGTERM."""

import re
import signal
import subprocess
import sys

import pytest

from stages.acquire.devices.modbus import LinkPolicy, ModbusLink
from stages.acquire.devices.simulator import DeviceSimulator, main
from stages.acquire.devices.tof_camera import ToFCamera


def test_cli_serves_the_devices_until_sigterm():
    proc = subprocess.Popen(
        [sys.executable, "-c", "import sys; from pipeline.cli import main; "
                               "sys.exit(main(['device', 'simulate', '--port', '0', '--seed', '4']))"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        match = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
        assert match, line + proc.stderr.read()
        with ModbusLink("127.0.0.1", int(match.group(1)), policy=LinkPolicy(timeout=2.0)) as link:
            tof = ToFCamera(link)
            assert tof.read_many("WIDTH", "HEIGHT") == {"WIDTH": 176, "HEIGHT": 144}
            frame = tof.capture()
        with DeviceSimulator(seed=4) as sim, ModbusLink(sim.host, sim.port) as link:
            same = ToFCamera(link).capture()     # the same seed in-process gives the same frame
        assert (frame.depth == same.depth).all()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_cli_refuses_bad_faults_in_one_line(capsys):
    assert main(["simulate", "--port", "0", "--faults", "melt"]) == 2
    out = capsys.readouterr().out.strip()
    assert out.count("\n") == 0 and "fault 'melt'" in out


def test_cli_reports_a_busy_port(capsys):
    with DeviceSimulator() as sim:
        assert main(["simulate", "--port", str(sim.port)]) == 2
    assert f"127.0.0.1:{sim.port}" in capsys.readouterr().out


def test_cli_needs_the_simulate_command():
    with pytest.raises(SystemExit):
        main([])
