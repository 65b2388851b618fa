"""A small ONVIF PTZ camera for the tests: a real HTTP server answering the SOAP 1.2
operations the driver uses (device GetCapabilities, media GetProfiles, PTZ AbsoluteMove and
GetStatus) as a camera would, refusing positions outside the generic spaces with a SOAP fault
and requests without the expected WS-Security user."""

from __future__ import annotations

import threading
import xml.etree.ElementTree as ET
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

SOAP = "http://www.w3.org/2003/05/soap-envelope"
TT = "http://www.onvif.org/ver10/schema"
NS = {"tds": "http://www.onvif.org/ver10/device/wsdl",
      "trt": "http://www.onvif.org/ver10/media/wsdl",
      "tptz": "http://www.onvif.org/ver20/ptz/wsdl", "tt": TT}
WSSE = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-secext-1.0.xsd"


def _envelope(body: str) -> bytes:
    namespaces = " ".join(f'xmlns:{k}="{v}"' for k, v in NS.items())
    return (f'<?xml version="1.0" encoding="UTF-8"?><s:Envelope xmlns:s="{SOAP}" {namespaces}>'
            f"<s:Body>{body}</s:Body></s:Envelope>").encode()


def _fault(reason: str) -> bytes:
    return _envelope(f"<s:Fault><s:Code><s:Value>s:Sender</s:Value></s:Code><s:Reason>"
                     f'<s:Text xml:lang="en">{reason}</s:Text></s:Reason></s:Fault>')


class OnvifStub:
    """The camera: ``position`` (pan, tilt, zoom in ONVIF generic spaces), ``calls``
    (operation names received, in order), on 127.0.0.1:``port`` once started."""

    def __init__(self, user: str = "admin") -> None:
        self.user = user
        self.position = [0.0, 0.0, 0.0]
        self.calls: list[str] = []
        self.moves: list[tuple[float, float, float]] = []
        stub = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # quiet
                pass

            def do_POST(self):
                body = self.rfile.read(int(self.headers.get("Content-Length", 0)))
                status, reply = stub.handle(body)
                self.send_response(status)
                self.send_header("Content-Type", "application/soap+xml; charset=utf-8")
                self.send_header("Content-Length", str(len(reply)))
                self.end_headers()
                self.wfile.write(reply)

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.server.server_address[1]
        self._thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> OnvifStub:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()

    def handle(self, raw: bytes) -> tuple[int, bytes]:
        root = ET.fromstring(raw)
        user = root.find(f".//{{{WSSE}}}Username")
        operation = root.find(f"{{{SOAP}}}Body")[0]
        name = operation.tag.rsplit("}", 1)[-1]
        self.calls.append(name)
        if user is None or user.text != self.user:
            return 400, _fault("not authorized")
        base = f"http://127.0.0.1:{self.port}/onvif"
        if name == "GetCapabilities":
            return 200, _envelope(
                "<tds:GetCapabilitiesResponse><tds:Capabilities>"
                f"<tt:Media><tt:XAddr>{base}/media_service</tt:XAddr><tt:StreamingCapabilities>"
                "<tt:RTPMulticast>false</tt:RTPMulticast><tt:RTP_TCP>true</tt:RTP_TCP>"
                "<tt:RTP_RTSP_TCP>true</tt:RTP_RTSP_TCP></tt:StreamingCapabilities></tt:Media>"
                f"<tt:PTZ><tt:XAddr>{base}/ptz_service</tt:XAddr></tt:PTZ>"
                "</tds:Capabilities></tds:GetCapabilitiesResponse>")
        if name == "GetProfiles":
            return 200, _envelope('<trt:GetProfilesResponse><trt:Profiles token="profile_1" '
                                  'fixed="true"><tt:Name>main</tt:Name></trt:Profiles>'
                                  "</trt:GetProfilesResponse>")
        if name == "AbsoluteMove":
            pan_tilt = operation.find(f".//{{{TT}}}PanTilt")
            zoom = operation.find(f".//{{{TT}}}Zoom")
            target = (float(pan_tilt.get("x")), float(pan_tilt.get("y")), float(zoom.get("x")))
            if not (-1 <= target[0] <= 1 and -1 <= target[1] <= 1 and 0 <= target[2] <= 1):
                return 400, _fault("ter:InvalidPosition")
            self.position = list(target)
            self.moves.append(target)
            return 200, _envelope("<tptz:AbsoluteMoveResponse/>")
        if name == "GetStatus":
            x, y, z = self.position
            return 200, _envelope(
                "<tptz:GetStatusResponse><tptz:PTZStatus><tt:Position>"
                f'<tt:PanTilt x="{x}" y="{y}"/><tt:Zoom x="{z}"/></tt:Position>'
                "<tt:MoveStatus><tt:PanTilt>IDLE</tt:PanTilt><tt:Zoom>IDLE</tt:Zoom>"
                "</tt:MoveStatus><tt:UtcTime>2026-01-01T00:00:00Z</tt:UtcTime>"
                "</tptz:PTZStatus></tptz:GetStatusResponse>")
        return 400, _fault(f"ter:ActionNotSupported {name}")
