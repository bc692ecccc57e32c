"""A replica set on this machine: K explorer servers behind Debian's nginx on localhost, and
a class opening the link at the same moment, through the proxy.

    python benchmarks/replicas.py [--replicas 2] [--sessions 1 10 40] [--background 3]

Starts K servers as the README's serve command does (``python -m app.serve``, each
RPAM_NUM_PROCS=1 on its own port, RPAM_ALLOW_ORIGIN naming the proxy), and nginx (Debian's
package; as root ``apt-get install nginx``) with a configuration written to a temporary
folder: one upstream of the K servers, chosen by a hash of the client's whole address
(``hash $remote_addr consistent``; nginx's ``ip_hash`` hashes only the first three octets
of an IPv4 address, so every 127.0.0.k client would land on one server), the websocket
upgrade headers of docs/deployment.md, and a log of which server took each request. The page's GET and
its websocket come from the same address, so they reach the same server, as a session
needs. Then runs benchmarks/opening.py's measurement against the proxy with the clients
leaving from 127.0.0.1 ... 127.0.0.64 in turn (``--sources``), so that one machine's
clients look like a class's many machines. The server time per session is the K servers'
CPU time (not nginx's) over the opening, divided by N. Stops everything at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load(name):
    spec = importlib.util.spec_from_file_location(f"rpam_bench_{name}", ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


opening = _load("opening")
load, latency = opening.load, _load("latency")

NGINX_CONF = """\
worker_processes 1;
pid {tmp}/nginx.pid;
error_log {tmp}/nginx-error.log warn;
events {{ worker_connections 4096; }}
http {{
    log_format spread '$remote_addr $upstream_addr $request_method $uri';
    access_log {tmp}/access.log spread;
    client_body_temp_path {tmp}/body;
    proxy_temp_path {tmp}/proxy;
    fastcgi_temp_path {tmp}/fastcgi;
    uwsgi_temp_path {tmp}/uwsgi;
    scgi_temp_path {tmp}/scgi;
    upstream rpam {{
        hash $remote_addr consistent;   # sticky per client address (see the docstring)
{servers}
    }}
    server {{
        listen 127.0.0.1:{port};
        location / {{
            proxy_pass http://rpam;
            proxy_http_version 1.1;
            proxy_set_header Upgrade $http_upgrade;
            proxy_set_header Connection "upgrade";
            proxy_set_header Host $host;
            proxy_set_header X-Forwarded-For $proxy_add_x_forwarded_for;
            proxy_buffering off;
            proxy_read_timeout 120s;
        }}
    }}
}}
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--replicas", type=int, default=2)
    ap.add_argument("--sessions", type=int, nargs="+", default=[1, 10, 40])
    ap.add_argument("--background", type=int, default=3)
    ap.add_argument("--sources", type=int, default=64)
    args = ap.parse_args(argv)
    nginx = shutil.which("nginx") or "/usr/sbin/nginx"
    if not os.path.exists(nginx):
        print("replicas.py: nginx is missing (as root: apt-get install nginx)", file=sys.stderr)
        return 2
    opening.SOURCES = max(1, min(args.sources, 254))
    with tempfile.TemporaryDirectory() as tmp:
        proxy = latency.free_port()
        ports = [latency.free_port() for _ in range(args.replicas)]
        origin = f"127.0.0.1:{proxy},localhost:{proxy}"
        log_path = Path(tmp) / "servers.log"
        # one parent shell for the K servers, so that their CPU time is its family's
        script = " & ".join(f"RPAM_PORT={p} {sys.executable} -m app.serve" for p in ports)
        env = dict(os.environ, RPAM_NUM_PROCS="1", RPAM_ALLOW_ORIGIN=origin)
        with open(log_path, "w") as log:
            servers = subprocess.Popen(["sh", "-c", script + " & wait"], cwd=ROOT, env=env,
                                       stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        conf = Path(tmp) / "nginx.conf"
        conf.write_text(NGINX_CONF.format(tmp=tmp, port=proxy,
                                          servers="\n".join(f"        server 127.0.0.1:{p};" for p in ports)))
        ng = None
        try:
            for p in ports:
                latency.wait_http(f"http://127.0.0.1:{p}/liveness", servers)
            ng = subprocess.Popen([nginx, "-c", str(conf), "-g", "daemon off;"], stderr=subprocess.STDOUT,
                                  stdout=open(Path(tmp) / "nginx.out", "w"))
            deadline = time.monotonic() + 15
            while True:
                try:
                    latency.wait_http(f"http://127.0.0.1:{proxy}/liveness", ng)
                    break
                except Exception:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
            print(f"nginx {proxy} -> {args.replicas} x python -m app.serve ({', '.join(map(str, ports))}), "
                  f"hash $remote_addr; clients from 127.0.0.1..{opening.SOURCES}; idle RSS of the servers "
                  f"{load.rss_mb(servers.pid):.0f} MB")
            kids = [p for p in load._family(servers.pid) if p != servers.pid]
            cpu0 = {p: load.cpu_s(p) for p in kids}
            asyncio.run(opening.run(args, f"http://127.0.0.1:{proxy}/", servers.pid, log_path))
            # how the class was spread: each server's share of the CPU time of the whole run
            used = {p: load.cpu_s(p) - cpu0[p] for p in kids}
            total = sum(used.values()) or 1.0
            print("CPU time per server over the run: " + ", ".join(
                f"pid {p}: {u:.1f} s ({100 * u / total:.0f} %)" for p, u in used.items()))
            spread = {}
            for line in Path(tmp, "access.log").read_text(errors="replace").splitlines():
                f = line.split()
                if len(f) >= 4 and f[2] == "GET" and f[3] in ("/", "/ws"):
                    spread.setdefault(f[1], {}).setdefault(f[3], 0)
                    spread[f[1]][f[3]] += 1
            print("requests per server (nginx's log): " + "; ".join(
                f"{u}: {c.get('/', 0)} pages, {c.get('/ws', 0)} websockets" for u, c in sorted(spread.items())))
            errs = Path(tmp, "nginx-error.log").read_text(errors="replace").strip().splitlines()
            print(f"nginx error log: {len(errs)} line(s)" + (f"; first: {errs[0][:300]}" if errs else ""))
        finally:
            if ng is not None:
                ng.terminate()
                ng.wait(10)
            os.killpg(servers.pid, 15)
            servers.wait(15)
    print("targets (issue 13, one machine): <= 0.2 s of server time per session; N = 40 all open within "
          "10 s with 0 errors; changes meanwhile p95 <= 4x the alone p50")
    return 0


if __name__ == "__main__":
    sys.exit(main())
