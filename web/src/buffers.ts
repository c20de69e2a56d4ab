/**
 * Buffers for a count that changes from frame to frame: they grow
 * geometrically (to at least twice their size) when a frame needs more, and
 * never shrink, so a population that rises and falls reallocates only a few
 * times (log₂ of its largest count), not every frame; what is drawn is the
 * first n (three.js's drawRange). Free of three.js, so it can be tested alone.
 */

/** The capacity to hold `needed` items after `capacity`: unchanged when it
 * fits, else at least doubled (and at least `minimum`). */
export function grownCapacity(capacity: number, needed: number, minimum = 1024): number {
  if (needed <= capacity) return capacity;
  return Math.max(needed, 2 * capacity, minimum);
}

/** Float32 arrays of `width` values per item, all of one capacity in items. */
export class GrowableArrays {
  capacity = 0;
  /** How many times the arrays were replaced by larger ones. */
  reallocations = 0;
  arrays: Float32Array<ArrayBuffer>[];

  constructor(
    readonly widths: number[],
    readonly minimum = 1024,
  ) {
    this.arrays = widths.map(() => new Float32Array(0));
  }

  /** Makes room for n items; true when the arrays were replaced (their
   * contents are then zero: the caller fills the first n). */
  ensure(n: number): boolean {
    const capacity = grownCapacity(this.capacity, n, this.minimum);
    if (capacity === this.capacity) return false;
    this.capacity = capacity;
    this.arrays = this.widths.map((w) => new Float32Array(w * capacity));
    this.reallocations++;
    return true;
  }
}

/** A Uint32 index buffer that grows the same way. */
export class GrowableIndices {
  capacity = 0;
  reallocations = 0;
  array: Uint32Array<ArrayBuffer> = new Uint32Array(0);

  constructor(readonly minimum = 1024) {}

  ensure(n: number): boolean {
    const capacity = grownCapacity(this.capacity, n, this.minimum);
    if (capacity === this.capacity) return false;
    this.capacity = capacity;
    this.array = new Uint32Array(capacity);
    this.reallocations++;
    return true;
  }
}
