// Decode candump -L lines from stdin with canboatjs (FromPgn); one JSON line per input line ("null" when
// canboatjs gives nothing). Run with NODE_PATH pointing at a node_modules that has @canboat/canboatjs.
const { FromPgn } = require('@canboat/canboatjs')
const parser = new FromPgn({ returnNulls: false })
parser.on('error', () => {})
const lines = require('fs').readFileSync(0, 'utf8').split('\n').filter((l) => l.trim())
for (const l of lines) {
  let m
  try {
    m = parser.parseString(l)
  } catch (e) {
    m = undefined
  }
  console.log(JSON.stringify(m ? { pgn: m.pgn, src: m.src, fields: m.fields } : null))
}
