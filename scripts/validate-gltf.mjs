#!/usr/bin/env node
// Validates glTF/GLB files with the Khronos glTF validator (npm gltf-validator,
// installed into .tools/ by scripts/setup.sh).
// usage: node scripts/validate-gltf.mjs FILE... ; prints one summary line per
// file and exits 1 if any file has validation errors, 2 on usage problems.
import { createRequire } from 'module';
import fs from 'fs';
import path from 'path';
import { fileURLToPath } from 'url';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(import.meta.url);
const modDir = process.env.FAIRMESH_GLTF_VALIDATOR ||
  path.join(here, '..', '.tools', 'gltf-validator', 'node_modules', 'gltf-validator');
let validator;
try {
  validator = require(modDir);
} catch (e) {
  console.error(`validate-gltf: gltf-validator not found at ${modDir} (run scripts/setup.sh)`);
  process.exit(2);
}
const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: validate-gltf.mjs FILE...');
  process.exit(2);
}
let failed = false;
for (const file of files) {
  const data = new Uint8Array(fs.readFileSync(file));
  const dir = path.dirname(file);
  let report;
  try {
    report = await validator.validateBytes(data, {
    uri: file,
    maxIssues: 100,
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, d) => err ? reject(err.toString()) : resolve(new Uint8Array(d)));
    }),
  });
  } catch (e) {
    console.log(`${file}: not a glTF asset (${e})`);
    failed = true;
    continue;
  }
  const n = report.issues;
  const errs = report.issues.messages.filter((m) => m.severity === 0);
  console.log(`${file}: ${n.numErrors} errors, ${n.numWarnings} warnings, ${n.numInfos} infos, ${n.numHints} hints`);
  for (const m of report.issues.messages.filter((m) => m.severity <= 1).slice(0, 20)) {
    console.log(`  ${m.severity === 0 ? 'error' : 'warning'} ${m.code} ${m.pointer || ''}: ${m.message}`);
  }
  if (n.numErrors > 0 || errs.length > 0) failed = true;
}
process.exit(failed ? 1 : 0);
