"""The ONVIF PTZ driver through onvif-zeep against a local SOAP camera (tests/onvif_stub.py),
and the service running on it."""

from __future__ import annotations

import httpx
import pytest
from onvif_stub import OnvifStub
from service_support import PANORAMA, join, running, wait_for

from camplan.frames import Camera, Frame
from camplan.service.app import ServiceConfig
from camplan.service.drivers import LimitError
from camplan.service.onvif_ptz import OnvifCamera

LIMITS = Camera(pan=(0.0, 1600.0), tilt=(0.0, 600.0), zoom=(25.0, 150.0))


@pytest.fixture(scope="module")
def onvif():
    """One stub camera and one driver for the module (parsing the WSDLs takes seconds)."""
    with OnvifStub() as stub:
        yield stub, OnvifCamera("127.0.0.1", stub.port, "admin", "secret", LIMITS)


def test_absolute_move_and_status_round_trip(onvif):
    stub, camera = onvif
    assert stub.calls[0] == "GetCapabilities" and "GetProfiles" in stub.calls
    camera.move_to(Frame(1600.0, 0.0, 25.0))  # right edge, top, narrowest
    assert stub.moves[-1] == pytest.approx((1.0, 1.0, 1.0))
    camera.move_to(Frame(400.0, 450.0, 150.0))
    assert stub.moves[-1] == pytest.approx((-0.5, -0.5, 0.0))
    assert camera.position() == pytest.approx((400.0, 450.0, 150.0))
    # outside the limits: refused before anything is sent
    for bad in ((1700.0, 10.0, 50.0), (10.0, 10.0, 10.0), (float("nan"), 1.0, 50.0)):
        with pytest.raises(LimitError):
            camera.move_to(Frame(*bad))
    assert len(stub.moves) == 2 and stub.calls.count("AbsoluteMove") == 2


def test_wrong_user_is_refused_by_the_camera():
    with OnvifStub(user="operator") as stub, pytest.raises(Exception):  # noqa: B017
        OnvifCamera("127.0.0.1", stub.port, "admin", "secret", LIMITS)


def test_service_drives_the_onvif_camera(tmp_path, onvif):
    stub, camera = onvif
    stub.moves.clear()
    config = ServiceConfig(driver=camera, db_path=tmp_path / "s.sqlite",
                           panorama=PANORAMA, cycle_seconds=0.3, method="grid")
    with running(config) as url, httpx.Client(base_url=url) as client:
        _, headers = join(client, "ann")
        client.post("/requests", json={"rect": [1200, 400, 1400, 550]}, headers=headers)
        frame = wait_for(lambda: client.get("/frame").json()["frame"])
        wait_for(lambda: stub.moves)
        assert client.get("/frame").json()["fault"] is None
    assert camera.from_onvif(*stub.moves[0]) == pytest.approx(
        (frame["x"], frame["y"], frame["z"]))
    assert all(-1 <= p <= 1 and -1 <= t <= 1 and 0 <= z <= 1 for p, t, z in stub.moves)
