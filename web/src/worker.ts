/**
 * Receives frames off the main thread. Live: a WebSocket; bake: fetches.
 * Only the newest frame is kept: when the page asks for one ("want"), it
 * gets the latest that arrived since it last asked, and older ones are
 * dropped, so a slow page never holds back the simulation or the socket.
 */

import { withoutQuery } from "./token";

export type ToWorker =
  | { type: "connect"; url: string }
  | { type: "want" }
  | { type: "send"; message: unknown }
  | { type: "fetch"; url: string };

export type FromWorker =
  | { type: "frame"; buffer: ArrayBuffer; received: number }
  | { type: "message"; data: unknown }
  | { type: "status"; connected: boolean; reason?: string };

const post = (m: FromWorker, transfer: Transferable[] = []) =>
  (self as unknown as { postMessage(m: FromWorker, t: Transferable[]): void }).postMessage(m, transfer);

let socket: WebSocket | null = null;
let latest: ArrayBuffer | null = null;
let wanted = false;
let received = 0;
let fetching = false;
let pendingUrl: string | null = null;

function deliver(): void {
  if (wanted && latest) {
    const buffer = latest;
    latest = null;
    wanted = false;
    post({ type: "frame", buffer, received }, [buffer]);
  }
}

async function fetchFrame(url: string): Promise<void> {
  if (fetching) {
    pendingUrl = url; // only the newest request matters
    return;
  }
  fetching = true;
  try {
    const r = await fetch(url);
    if (r.ok) {
      latest = await r.arrayBuffer();
      received++;
      wanted = true;
      deliver();
    } else {
      const why = (await r.text()).trim().slice(0, 300);
      post({ type: "message", data: { type: "error", message: `${withoutQuery(url)}: HTTP ${r.status}${why ? `: ${why}` : ""}` } });
    }
  } catch (e) {
    post({ type: "message", data: { type: "error", message: String(e) } });
  } finally {
    fetching = false;
    if (pendingUrl) {
      const next = pendingUrl;
      pendingUrl = null;
      void fetchFrame(next);
    }
  }
}

self.onmessage = (event: MessageEvent<ToWorker>) => {
  const m = event.data;
  if (m.type === "connect") {
    socket = new WebSocket(m.url);
    socket.binaryType = "arraybuffer";
    socket.onopen = () => post({ type: "status", connected: true });
    socket.onclose = (e) => post({ type: "status", connected: false, reason: e.reason || `closed (${e.code})` });
    socket.onmessage = (e) => {
      if (typeof e.data === "string") {
        try {
          post({ type: "message", data: JSON.parse(e.data) });
        } catch {
          post({ type: "message", data: { type: "error", message: "unreadable message from the server" } });
        }
      } else {
        latest = e.data as ArrayBuffer; // an older one not yet taken is dropped
        received++;
        deliver();
      }
    };
  } else if (m.type === "want") {
    wanted = true;
    deliver();
  } else if (m.type === "send") {
    if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(m.message));
  } else if (m.type === "fetch") {
    void fetchFrame(m.url);
  }
};
