// The page's shared state in one place: the robot being viewed and the list of checkpoints. Panels read it
// here and subscribe to its changes ('robot', 'checkpoints'); nothing else keeps a copy or writes
// localStorage (the robot is remembered across visits).

const ROBOT_KEY = 'ictrl.robot';

class Store extends EventTarget {
  #robot = null;
  #checkpoints = [];

  /** The robot being viewed (a name), or the one remembered from the last visit before one is picked. */
  get robot() { return this.#robot ?? localStorage.getItem(ROBOT_KEY); }

  /** Every checkpoint as `GET /api/checkpoints` lists it. */
  get checkpoints() { return this.#checkpoints; }

  /** Every pick is announced, the same robot again too (panels go back to it). */
  setRobot(name) {
    this.#robot = name;
    localStorage.setItem(ROBOT_KEY, name);
    this.dispatchEvent(new CustomEvent('robot', { detail: name }));
  }

  setCheckpoints(list) {
    this.#checkpoints = list;
    this.dispatchEvent(new CustomEvent('checkpoints', { detail: list }));
  }
}

export const store = new Store();
