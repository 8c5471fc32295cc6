// The server's token for changes, when it needs one: asked once by the Schedules panel (or
// given as ?token= for the live socket), kept in this module's memory for the page's life only —
// never written to storage or the URL — and sent only to this page's own server (an
// Authorization header, or the `token` of a socket message).
let token = '';

export const getToken = () => token;

export function setToken(t) {
  token = String(t || '');
}
