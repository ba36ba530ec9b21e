// The project this page shows (issue #23): one `provis serve --data DIR` serves every project
// of its store, project NAME under `/p/NAME/` (its page, `ws`, `api/…`, `textures/…`,
// `docs/…`), the default project (the one named on the command line) at the root. The base
// path is computed once from the page's address, and every URL the viewer fetches or connects
// to is made with `url()`. The project switcher lists `GET /api/projects` (the projects the
// signed-in user may open): hidden when the route is 404 (a server in memory) or lists one
// project. Names from the server always go through textContent.

/** `/p/NAME/` when `pathname` starts with it (NAME one path segment), else `/`. */
export function basePath(pathname) {
  const m = /^\/p\/([^/]+)\//.exec(pathname || '/');
  return m ? `/p/${m[1]}/` : '/';
}

/** The project NAME of `/p/NAME/…` (decoded), or null at the root (the default project). */
export function projectOf(pathname) {
  const m = /^\/p\/([^/]+)\//.exec(pathname || '/');
  if (!m) return null;
  try {
    return decodeURIComponent(m[1]);
  } catch {
    return m[1];
  }
}

/**
 * `path` (no leading slash: `api/scene`, `ws`, `textures/Floor/3`) under `base`.
 * @param {string} base `/` or `/p/NAME/`
 * @param {string} path
 */
export function joinBase(base, path) {
  return `${base}${String(path).replace(/^\/+/, '')}`;
}

/** The page of project `name`: `/p/NAME/`. */
export function projectPath(name) {
  return `/p/${encodeURIComponent(name)}/`;
}

/**
 * The switcher's entries for the JSON of `/api/projects`: one per project, in the server's
 * order, with its link (the server's `url` when it is a path, else `/p/NAME/`) and whether it
 * is the one shown (`current` names it; at the root, null: the default project, the one the
 * listing marks `default: true`). Entries without a string name are dropped.
 * @param {unknown} list
 * @param {string | null} current
 * @returns {Array<{name: string, href: string, role: string | null, revision: number | null, current: boolean}>}
 */
export function switcherEntries(list, current) {
  if (!Array.isArray(list)) return [];
  const out = [];
  for (const p of list) {
    if (!p || typeof p.name !== 'string' || !p.name) continue;
    const isCurrent = current != null ? p.name === current : p.default === true;
    out.push({
      name: p.name,
      href: typeof p.url === 'string' && p.url.startsWith('/') && !p.url.startsWith('//') ? p.url : projectPath(p.name),
      role: typeof p.role === 'string' ? p.role : null,
      revision: Number.isFinite(p.revision) ? p.revision : null,
      current: isCurrent,
    });
  }
  return out;
}

/** Whether the switcher shows for these entries: more than one project to choose from. */
export function showSwitcher(entries) {
  return entries.length > 1;
}

/** The document's title: "office · Provis", or "Provis" when the name is not known. */
export function pageTitle(name) {
  return name ? `${name} · Provis` : 'Provis';
}

/** This page's project: its base path, its name (null at the root until the listing says), and the URLs under it. */
export class Project {
  /** @param {string} pathname location.pathname */
  constructor(pathname) {
    this.base = basePath(pathname);
    /** The name from the address, or null at the root. */
    this.name = projectOf(pathname);
    /** The switcher's entries, once `/api/projects` answered; the state of that request. */
    this.entries = [];
    this.state = 'idle'; // 'ok', 'none' (404: a server in memory), 'error'
  }

  /** A path under this project (`api/scene`, `ws`, …). */
  url(path) {
    return joinBase(this.base, path);
  }

  /** The WebSocket URL of this project, for a page at `loc` (location). */
  wsUrl(loc) {
    return `${loc.protocol === 'https:' ? 'wss:' : 'ws:'}//${loc.host}${this.url('ws')}`;
  }

  /** Loads `/api/projects` (at the root: the listing is the server's, not a project's). */
  async load(fetchFn = fetch) {
    let response;
    try {
      response = await fetchFn('/api/projects', { cache: 'no-store' });
    } catch {
      this.state = 'error';
      return this.entries;
    }
    if (response.status === 404) {
      this.state = 'none';
      return this.entries;
    }
    if (!response.ok) {
      this.state = 'error';
      return this.entries;
    }
    try {
      this.entries = switcherEntries(await response.json(), this.name);
      this.state = 'ok';
    } catch {
      this.state = 'error';
      return this.entries;
    }
    // At the root, the listing may say which project is the default (or have only one).
    if (this.name == null) {
      const def = this.entries.find((e) => e.current) || (this.entries.length === 1 ? this.entries[0] : null);
      if (def) {
        def.current = true;
        this.name = def.name;
      }
    }
    return this.entries;
  }
}

/**
 * What a page's address fragment asks to open (a prototype's link, R12): `#object=NAME` →
 * `{object: NAME}`, `#component=ID` → `{component: ID}` (percent-decoded), else null.
 */
export function parseLink(hash) {
  const m = /^#?(object|component)=(.+)$/.exec(String(hash || ''));
  if (!m) return null;
  let value = m[2];
  try {
    value = decodeURIComponent(value);
  } catch {
    // kept as written
  }
  return value ? { [m[1]]: value } : null;
}

/**
 * The link that opens the viewer of project `base` (at `origin`) on object `name`:
 * `ORIGIN/p/NAME/#object=Desk1` (`ORIGIN/#object=…` for the default project at the root).
 */
export function objectLink(origin, base, name) {
  return `${origin}${base}#object=${encodeURIComponent(name)}`;
}
