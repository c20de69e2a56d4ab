/**
 * The session token: `motes view` prints and opens the page's URL with
 * `?token=...`, and every request of the page carries it — fetches as a
 * query parameter, the WebSocket too (browsers let no header be set on
 * one). A page opened without it (reloaded at `/` after the first load)
 * has none here: the server's HttpOnly cookie carries it instead.
 */

/** The token in a page's query string (`location.search`), or null. */
export function tokenOf(search: string): string | null {
  return new URLSearchParams(search).get("token");
}

/** `path` resolved against `base`, with `token` as its `token` query parameter (none when null). */
export function withToken(path: string, base: string, token: string | null): string {
  const url = new URL(path, base);
  if (token !== null) url.searchParams.set("token", token);
  return url.href;
}

/** The WebSocket URL (ws: or wss:, as the page's http: or https:) of `path`, with the token. */
export function socketUrl(path: string, base: string, token: string | null): string {
  const url = new URL(withToken(path, base, token));
  url.protocol = url.protocol === "https:" ? "wss:" : "ws:";
  return url.href;
}

/** `url` without its query (what an error message may show: never the token). */
export function withoutQuery(url: string): string {
  const u = new URL(url);
  return `${u.origin}${u.pathname}`;
}
