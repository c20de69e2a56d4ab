import { describe, expect, it } from "vitest";
import { socketUrl, tokenOf, withToken, withoutQuery } from "../src/token";

const BASE = "http://127.0.0.1:8123/?token=abc-_9";

describe("the session token", () => {
  it("is read from the page's query string", () => {
    expect(tokenOf("?token=abc-_9")).toBe("abc-_9");
    expect(tokenOf("?a=1&token=x%2By")).toBe("x+y");
    expect(tokenOf("")).toBeNull();
  });
  it("is carried by fetches, relative to the page", () => {
    expect(withToken("api/frames/3", BASE, "abc-_9")).toBe("http://127.0.0.1:8123/api/frames/3?token=abc-_9");
    expect(withToken("api/info", "http://127.0.0.1:8123/", null)).toBe("http://127.0.0.1:8123/api/info");
  });
  it("is carried by the WebSocket, whose scheme follows the page's", () => {
    expect(socketUrl("ws", BASE, "abc-_9")).toBe("ws://127.0.0.1:8123/ws?token=abc-_9");
    expect(socketUrl("ws", "https://[::1]:9000/x/", "t")).toBe("wss://[::1]:9000/x/ws?token=t");
  });
  it("is left out of what error messages show", () => {
    expect(withoutQuery("http://127.0.0.1:8123/api/frames/3?token=abc")).toBe("http://127.0.0.1:8123/api/frames/3");
  });
});
