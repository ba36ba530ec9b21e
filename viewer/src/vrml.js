// What the viewer reads from the snapshot's VRML97 text (the server writes it normalised:
// every object DEF-named, Transform fields before `children`): each DEF-named Transform's
// local transform (the VRML decomposition, ISO/IEC 14772-1 §6.52), each DEF-named Shape's
// material name, and the first Viewpoint. It is a tokenizer with a brace-depth walk, not a
// parser: anything it does not understand is skipped, never fatal.

const WORD = /[^\s,{}\[\]"#]+/y;

/** Splits VRML97 text into tokens: words (numbers, names, keywords), braces, brackets, strings. */
export function tokenize(text) {
  const tokens = [];
  let i = 0;
  const n = text.length;
  while (i < n) {
    const c = text[i];
    if (c === '#') {
      while (i < n && text[i] !== '\n' && text[i] !== '\r') i++;
    } else if (c === ' ' || c === '\t' || c === '\n' || c === '\r' || c === ',') {
      i++;
    } else if (c === '{' || c === '}' || c === '[' || c === ']') {
      tokens.push(c);
      i++;
    } else if (c === '"') {
      let j = i + 1;
      let s = '';
      while (j < n && text[j] !== '"') {
        if (text[j] === '\\' && j + 1 < n) j++;
        s += text[j];
        j++;
      }
      tokens.push({ string: s });
      i = j + 1;
    } else {
      WORD.lastIndex = i;
      const m = WORD.exec(text);
      if (!m) {
        i++;
        continue;
      }
      tokens.push(m[0]);
      i += m[0].length;
    }
  }
  return tokens;
}

/** The rotation `axis, angle` (VRML SFRotation) as a unit quaternion [x, y, z, w]. */
export function axisAngleToQuaternion([x, y, z, angle]) {
  const len = Math.hypot(x, y, z);
  if (!(len > 0) || !Number.isFinite(angle)) return [0, 0, 0, 1];
  const s = Math.sin(angle / 2) / len;
  return [x * s, y * s, z * s, Math.cos(angle / 2)];
}

/** The identity transform in the protocol's form (docs/protocol.md: every field written). */
export function identityTransform() {
  return {
    translation: [0, 0, 0],
    rotation: [0, 0, 0, 1],
    scale: [1, 1, 1],
    scale_orientation: [0, 0, 0, 1],
    center: [0, 0, 0],
  };
}

const TRANSFORM_FIELDS = {
  translation: ['translation', 3, (v) => v],
  rotation: ['rotation', 4, axisAngleToQuaternion],
  scale: ['scale', 3, (v) => v],
  scaleOrientation: ['scale_orientation', 4, axisAngleToQuaternion],
  center: ['center', 3, (v) => v],
};

function numbers(tokens, at, count) {
  const out = [];
  for (let k = 0; k < count; k++) {
    const v = Number(tokens[at + k]);
    if (!Number.isFinite(v)) return null;
    out.push(v);
  }
  return out;
}

/**
 * Reads the snapshot's VRML: `{ transforms: Map<name, transform>, materials: Map<shape name,
 * material name>, viewpoint: {position, orientation, fieldOfView} | null }`.
 */
export function readScene(text) {
  const tokens = tokenize(text);
  const transforms = new Map();
  const materials = new Map();
  let viewpoint = null;
  // Stack of the DEF-named nodes we are inside: {name, type, depth}.
  const stack = [];
  let depth = 0;
  for (let i = 0; i < tokens.length; i++) {
    const t = tokens[i];
    if (t === '{' || t === '[') {
      depth++;
      continue;
    }
    if (t === '}' || t === ']') {
      depth--;
      while (stack.length && stack[stack.length - 1].depth > depth) stack.pop();
      continue;
    }
    if (t === 'DEF' && typeof tokens[i + 1] === 'string' && typeof tokens[i + 2] === 'string' && tokens[i + 3] === '{') {
      const name = tokens[i + 1];
      const type = tokens[i + 2];
      stack.push({ name, type, depth: depth + 1 });
      if (type === 'Transform') {
        const tr = identityTransform();
        let j = i + 4;
        while (j < tokens.length && typeof tokens[j] === 'string' && TRANSFORM_FIELDS[tokens[j]]) {
          const [key, count, convert] = TRANSFORM_FIELDS[tokens[j]];
          const v = numbers(tokens, j + 1, count);
          if (!v) break;
          tr[key] = convert(v);
          j += 1 + count;
        }
        transforms.set(name, tr);
      } else if (type === 'Viewpoint' && !viewpoint) {
        viewpoint = readViewpoint(tokens, i + 4);
      }
      i += 3;
      depth++;
      continue;
    }
    if (t === 'material' && (tokens[i + 1] === 'DEF' || tokens[i + 1] === 'USE') && typeof tokens[i + 2] === 'string') {
      for (let k = stack.length - 1; k >= 0; k--) {
        if (stack[k].type === 'Shape') {
          materials.set(stack[k].name, tokens[i + 2]);
          break;
        }
      }
    }
  }
  return { transforms, materials, viewpoint };
}

function readViewpoint(tokens, at) {
  const vp = { position: [0, 0, 10], orientation: [0, 0, 0, 1], fieldOfView: 0.785398 };
  let j = at;
  while (j < tokens.length && tokens[j] !== '}') {
    const f = tokens[j];
    if (f === 'position') {
      const v = numbers(tokens, j + 1, 3);
      if (v) vp.position = v;
      j += 4;
    } else if (f === 'orientation') {
      const v = numbers(tokens, j + 1, 4);
      if (v) vp.orientation = axisAngleToQuaternion(v);
      j += 5;
    } else if (f === 'fieldOfView') {
      const v = numbers(tokens, j + 1, 1);
      if (v) vp.fieldOfView = v[0];
      j += 2;
    } else {
      j++;
    }
  }
  return vp;
}
