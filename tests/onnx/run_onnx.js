// Runs an exported KeyPose ONNX model with onnxruntime (CPU) on the inputs `keypose predict
// --save-tensors` wrote and compares its uvd with keypose's, to a tolerance (absolute, on the
// normalised uvd). The inputs must move the outputs: two different crops' uvd must lie further
// apart than 100 times the tolerance, or a comparison to that tolerance could not tell a model
// that ignores its input from one that reads it.
//   node run_onnx.js ORT_NODE_MODULES MODEL.onnx TENSORS_DIR TOLERANCE
const fs = require('fs');
const path = require('path');
const [modules, modelPath, dir, tolText] = process.argv.slice(2);
const ort = require(path.join(modules, 'onnxruntime-node'));

function readF32(file) {
  const b = fs.readFileSync(file);
  return new Float32Array(b.buffer, b.byteOffset, b.byteLength / 4);
}

(async () => {
  const shapes = JSON.parse(fs.readFileSync(path.join(dir, 'tensors.json'), 'utf8'));
  const input = readF32(path.join(dir, 'input.f32'));
  const want = readF32(path.join(dir, 'uvd.f32'));
  const session = await ort.InferenceSession.create(modelPath, {executionProviders: ['cpu']});
  const out = await session.run({images: new ort.Tensor('float32', input, shapes.input)});
  const got = out.uvd;
  if (JSON.stringify(got.dims) !== JSON.stringify(shapes.uvd)) {
    console.error(`uvd has shape ${JSON.stringify(got.dims)}, keypose gave ${JSON.stringify(shapes.uvd)}`);
    process.exit(1);
  }
  const tol = Number(tolText);
  let worst = 0, spread = 0;
  for (let i = 0; i < want.length; ++i) {
    worst = Math.max(worst, Math.abs(got.data[i] - want[i]));  // NaN stays NaN and fails below
    spread = Math.max(spread, Math.abs(want[i] - want[i % 3]));
  }
  const crops = shapes.uvd[0], per = want.length / crops;
  if (crops < 2) { console.error('need two crops to see the input move the output'); process.exit(1); }
  let apart = 0;
  for (let i = 0; i < per; ++i) apart = Math.max(apart, Math.abs(want[i] - want[per + i]));
  if (!(apart > 100 * tol)) {
    console.error(`the first two crops' uvd differ by at most ${apart.toExponential(2)}, not more than ` +
                  `100 x the tolerance ${tol}: the check could not see a wrong model`);
    process.exit(1);
  }
  if ('prob' in out) {  // each map sums to 1
    const hw = out.prob.dims[2] * out.prob.dims[3];
    for (let m = 0; m < out.prob.data.length / hw; ++m) {
      let s = 0;
      for (let i = 0; i < hw; ++i) s += out.prob.data[m * hw + i];
      if (Math.abs(s - 1) > 1e-4) { console.error(`prob map ${m} sums to ${s}`); process.exit(1); }
    }
  }
  const outputs = session.outputNames.join(', ');
  console.log(`${path.basename(modelPath)}: ${shapes.uvd[0]} crops, outputs ${outputs}; ` +
              `largest |onnxruntime - keypose| ${worst.toExponential(2)} (tolerance ${tol}; values differ between ` +
              `keypoints by up to ${spread.toFixed(3)}, between the first two crops by ${apart.toExponential(2)})`);
  process.exit(worst <= tol ? 0 : 1);
})().catch((e) => { console.error(e); process.exit(1); });
