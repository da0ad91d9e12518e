"""hybrid-race brings the graph up as separate processes and stops it cleanly."""

import os
import subprocess

from conftest import executable


def test_hybrid_race_starts_the_track_server_and_stops_cleanly(tmp_path):
    domain = str((int(os.environ["ROS_DOMAIN_ID"]) + 1) % 200)
    result = subprocess.run([executable("hybrid-race"), "--track", "Monza", "--out", str(tmp_path), "--domain-id", domain,
                             "--duration", "2", "--no-record", "--raceline-irp"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "track: Monza" in result.stdout
    assert "'track_server': 0" in result.stdout and "'simulator': 0" in result.stdout
    logs = list(tmp_path.glob("race_*/logs/track_server.log"))
    assert logs and "serving track 'Monza'" in logs[0].read_text()
